"""omniwarp on Ray Data: an :class:`Undistort` actor per worker over a ``ray.data.Dataset``.

Importable only where Ray is installed (``pip install "ray[data]"``; omniwarp does not depend
on it)::

    import ray, omniwarp.ray
    ds = ray.data.read_images("fisheye/", include_paths=True)
    out = ds.map_batches(
        omniwarp.ray.Undistort,
        fn_constructor_kwargs=dict(calib="calib_results.txt", view="perspective", sf=4),
        batch_format="numpy",
        batch_size=8,
        concurrency=2,          # actors; add num_gpus=1 for one GPU per actor
    )
    out.write_images("undistorted/", column="image", file_format="png")

Each actor builds its :class:`omniwarp.Undistorter` once (the calibration read, the engine
opened, on the CPU the LUT computed) and then undistorts every batch it is given.
"""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

try:
    import ray
except ImportError as e:  # pragma: no cover - exercised only without Ray
    raise ImportError(
        "omniwarp.ray needs Ray: pip install 'ray[data]' (omniwarp itself does not depend on it)"
    ) from e

from . import Camera, Undistorter

__all__ = ["Undistort"]


def _backend(backend: str) -> str:
    """``auto`` on a Ray worker: the GPU when Ray gave this actor one (``num_gpus``), else the
    native CPU path; any other name as it is."""
    if backend != "auto":
        return backend
    try:
        gpus = ray.get_gpu_ids()
    except Exception:  # not inside a Ray worker
        gpus = []
    return "gpu" if gpus else "native"


class Undistort:
    """A callable class for ``Dataset.map_batches(Undistort, fn_constructor_kwargs=...)``.

    ``calib``: the calibration file (any supported format), read on the actor (it must be on
    storage every node sees); ``camera``: which camera of a multi-camera file; ``backend``:
    ``auto`` (a GPU when Ray scheduled this actor on one, else native), ``gpu``, ``native`` or
    ``cpu``; ``column``: the image column (``image``, as ``read_images`` and ``from_items``
    name it); ``view``: the view and sampling keys of :class:`omniwarp.Undistorter`.

    Takes NumPy batches (``batch_format="numpy"``): the image column as one (B, H, W[, C])
    array or an object array of (H, W[, C]) arrays, each of the calibration's size; replaces it
    with the undistorted images (one (B, h, w[, C]) array) and keeps every other column.
    """

    def __init__(
        self,
        calib: str,
        camera: Optional[str] = None,
        backend: str = "auto",
        column: str = "image",
        **view: Any,
    ) -> None:
        self.column = column
        self.undistorter = Undistorter(
            Camera.load(calib, camera=camera), backend=_backend(backend), **view
        )

    def __call__(self, batch: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
        if self.column not in batch:
            raise ValueError(
                f"omniwarp.ray.Undistort: no column {self.column!r} in the batch "
                f"(columns: {', '.join(sorted(batch))})"
            )
        images = batch[self.column]
        u = self.undistorter
        out = [u(np.asarray(img)) for img in images]
        result = dict(batch)
        result[self.column] = np.stack(out) if out else np.asarray(images)
        return result
