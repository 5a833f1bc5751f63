"""Undistort a folder of fisheye images on Ray Data with an actor pool.

    pip install ./crates/omniwarp-py "ray[data]"
    python examples/ray_batch.py --calib assets/matsuren_0/calib_results.txt \
        --inputs FOLDER --out OUT_FOLDER [--actors 2] [--batch-size 8] [--view cylindrical ...]

Locally `ray.init()` starts a Ray instance on this machine. On a cluster, pass
`--address ray://HEAD:10001` (or run it on the head node with `--address auto`): the inputs,
the calibration file and the output folder must then be on storage every node sees (a shared
file system, or s3://... paths, which Ray Data reads and writes as it does local ones);
nothing changes in omniwarp. Add `--gpus-per-actor 1` to schedule each actor on a GPU
(omniwarp then uses the wgpu engine there; otherwise the native CPU path).
"""

import argparse
import time

import ray

import omniwarp.ray


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calib", required=True, help="calibration file (any supported format)")
    ap.add_argument("--camera", help="the camera of a multi-camera file")
    ap.add_argument("--inputs", required=True, help="folder (or s3://...) of fisheye images")
    ap.add_argument("--out", required=True, help="output folder for the PNGs")
    ap.add_argument("--actors", type=int, default=2, help="undistorting actors")
    ap.add_argument("--batch-size", type=int, default=8)
    ap.add_argument("--gpus-per-actor", type=float, default=0)
    ap.add_argument("--cpus-per-actor", type=float, default=1,
                    help="CPUs Ray reserves per actor; with as many actors as CPUs, give less "
                         "than 1 (e.g. 0.5) so that read_images' tasks can still be scheduled")
    ap.add_argument("--address", help="a Ray cluster (ray.init(address=...)); default local")
    ap.add_argument("--backend", default="auto", help="auto, gpu, native or cpu")
    ap.add_argument("--view", default="perspective")
    ap.add_argument("--sf", type=float)
    ap.add_argument("--hfov", type=float)
    ap.add_argument("--size", help="WxH")
    a = ap.parse_args()

    view = dict(view=a.view, sf=a.sf, hfov=a.hfov)
    if a.size:
        w, h = a.size.lower().split("x")
        view["size"] = (int(w), int(h))
    view = {k: v for k, v in view.items() if v is not None}

    ray.init(address=a.address)
    start = time.perf_counter()
    ds = ray.data.read_images(a.inputs, include_paths=True)
    gpus = dict(num_gpus=a.gpus_per_actor) if a.gpus_per_actor else {}
    out = ds.map_batches(
        omniwarp.ray.Undistort,
        fn_constructor_kwargs=dict(calib=a.calib, camera=a.camera, backend=a.backend, **view),
        batch_format="numpy",
        batch_size=a.batch_size,
        concurrency=a.actors,
        num_cpus=a.cpus_per_actor,
        **gpus,
    )
    out.write_images(a.out, column="image", file_format="png")
    n = ds.count()
    dt = time.perf_counter() - start
    print(f"{n} images in {dt:.1f} s ({n / dt:.1f} images/s) with {a.actors} actors -> {a.out}")


if __name__ == "__main__":
    main()
