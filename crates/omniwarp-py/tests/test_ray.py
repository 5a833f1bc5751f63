"""omniwarp.ray.Undistort on a local Ray instance (ray.init(num_cpus=2)): 24 images through
an actor pool, every output compared with the CLI's. Skipped, with the reason printed, only
where Ray is not installed (OMNIWARP_REQUIRE_RAY=1 makes that a failure)."""

import os

import numpy as np
import pytest

from conftest import SAMPLE_CALIB, noise

try:
    import ray
except ImportError as e:  # pragma: no cover
    if os.environ.get("OMNIWARP_REQUIRE_RAY") == "1":
        raise
    print(f"\nnote: Ray is not installed ({e}): the Ray test is skipped")
    pytest.skip(f"Ray is not installed ({e}); pip install 'ray[data]'", allow_module_level=True)

cv2 = pytest.importorskip("cv2")
import omniwarp  # noqa: E402
import omniwarp.ray  # noqa: E402

N = 24
FLAGS = ["--view", "cylindrical", "--hfov", "160", "--size", "320x160"]
VIEW = dict(view="cylindrical", hfov=160, size=(320, 160))


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             configure_logging=False, ignore_reinit_error=True)
    ctx = ray.data.DataContext.get_current()
    ctx.enable_progress_bars = False
    yield
    ray.shutdown()


def test_ray_actor_pool_equals_cli(local_ray, cli, sample_bgr, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    small = sample_bgr
    images = []
    for i in range(N):
        # The photo with a different noise pattern each: outputs tell inputs apart.
        img = np.clip(small.astype(np.int16) + noise(small.shape, np.uint8, seed=i) // 8 - 16,
                      0, 255).astype(np.uint8)
        images.append(img)
        # (imwrite reports a failed write, a full disk say, only by returning False)
        assert cv2.imwrite(str(src / f"img{i:02d}.png"), img), f"writing img{i:02d}.png"
    cli_out = tmp_path / "cli"
    cli("undistort", "--calib", SAMPLE_CALIB, src, "--out-dir", cli_out, "--backend", "native",
        *FLAGS)
    assert sorted(p.name for p in cli_out.iterdir()) == [f"img{i:02d}.png" for i in range(N)]

    ds = ray.data.from_items([{"image": img, "name": f"img{i:02d}"} for i, img in enumerate(images)])
    out = ds.map_batches(
        omniwarp.ray.Undistort,
        fn_constructor_kwargs=dict(calib=str(SAMPLE_CALIB), backend="native", **VIEW),
        batch_format="numpy",
        batch_size=4,
        concurrency=2,
        num_cpus=0.5,
    )
    rows = out.take_all()
    assert len(rows) == N
    for row in rows:
        want = cv2.imread(str(cli_out / f"{row['name']}.png"), cv2.IMREAD_UNCHANGED)
        assert row["image"].shape == want.shape == (160, 320, 3)
        assert np.array_equal(row["image"], want), row["name"]

    # read_images: the column as Ray Data gives it (RGB; the channels are independent, so the
    # result is the CLI's with the channels in that order), other columns kept.
    ds = ray.data.read_images(str(src), include_paths=True)
    rows = ds.map_batches(
        omniwarp.ray.Undistort,
        fn_constructor_kwargs=dict(calib=str(SAMPLE_CALIB), backend="native", **VIEW),
        batch_format="numpy", batch_size=8, concurrency=2,
        # Half a CPU per actor: with ray.init(num_cpus=2) two 1-CPU actors would hold both
        # CPUs and read_images' tasks could never be scheduled (the job hangs).
        num_cpus=0.5,
    ).take_all()
    assert len(rows) == N
    for row in rows:
        name = os.path.splitext(os.path.basename(row["path"]))[0]
        want = cv2.imread(str(cli_out / f"{name}.png"), cv2.IMREAD_UNCHANGED)[..., ::-1]
        assert np.array_equal(row["image"], want), name


def test_ray_undistort_errors():
    with pytest.raises(ValueError, match="unknown keyword argument"):
        omniwarp.ray.Undistort(calib=str(SAMPLE_CALIB), bogus=1)
    u = omniwarp.ray.Undistort(calib=str(SAMPLE_CALIB), backend="native", column="pixels", sf=4,
                               size=(64, 64))
    with pytest.raises(ValueError, match="no column 'pixels'"):
        u({"image": np.zeros((1, 1600, 1600, 3), np.uint8)})
    out = u({"pixels": np.zeros((2, 1600, 1600), np.uint8), "id": np.array([1, 2])})
    assert out["pixels"].shape == (2, 64, 64) and list(out["id"]) == [1, 2]
