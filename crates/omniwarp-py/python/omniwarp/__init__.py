"""omniwarp: undistortion of fisheye and omnidirectional images from NumPy.

The native engine (GPU through wgpu, a SIMD CPU path, an f64 reference) behind three names:

- :class:`Camera`: a calibration of any supported model, from any supported file format;
- :class:`Undistorter`: one camera, one view, many images (``u(image)``, ``u.lut()``,
  ``u.mask()``, ``u.view_json()``), picklable;
- :func:`undistort_files`: the CLI's batch (``omniwarp undistort --out-dir``).

``omniwarp.ray`` (importable when Ray is installed) runs an Undistorter per Ray actor over a
``ray.data.Dataset``.

>>> import omniwarp
>>> cam = omniwarp.Camera.load("calib_results.txt")          # doctest: +SKIP
>>> u = omniwarp.Undistorter(cam, view="cylindrical", hfov=150, size=(1280, 480))  # doctest: +SKIP
>>> out = u(img)                                              # doctest: +SKIP
"""

from ._omniwarp import VIEW_KEYS, Camera, Undistorter, __version__, undistort_files

__all__ = ["Camera", "Undistorter", "undistort_files", "VIEW_KEYS", "__version__"]
