"""omniwarp.Undistorter: dtypes, channels, strides, bad input, lut / mask / view_json."""

import json
import os

import numpy as np
import pytest

import omniwarp
from conftest import noise


@pytest.fixture(scope="module")
def u(small_cam):
    return omniwarp.Undistorter(small_cam, backend="native", hfov=100, size=(96, 64))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
@pytest.mark.parametrize("shape", [(120, 160), (120, 160, 1), (120, 160, 3), (120, 160, 4)])
def test_dtypes_and_channels(u, dtype, shape):
    img = noise(shape, dtype)
    out = u(img)
    assert out.dtype == dtype
    assert out.shape == (64, 96) + shape[2:]
    assert out.flags["C_CONTIGUOUS"]
    # The same as undistort().
    assert np.array_equal(out, u.undistort(img))
    # Channels are sampled independently: each channel equals the gray image of that channel
    # (this checks the RGB and RGBA layouts, uint16 RGB held as RGBA, float32 by planes).
    if len(shape) == 3:
        for c in range(shape[2]):
            gray = u(np.ascontiguousarray(img[:, :, c]))
            assert np.array_equal(out[:, :, c], gray), f"channel {c}"
    # Not all fill: the view shows the image.
    assert out.std() > 0


def test_dtypes_agree(u):
    """float32 of uint8 content gives the uint8 result within rounding."""
    img8 = noise((120, 160, 3), np.uint8, seed=3)
    out8 = u(img8).astype(np.float64)
    outf = u(img8.astype(np.float32)).astype(np.float64)
    # (the 8-bit paths weigh in fixed point: within one level of the float result)
    assert np.abs(out8 - outf).max() <= 1.0
    out16 = u(img8.astype(np.uint16) * 257).astype(np.float64) / 257
    assert np.abs(out8 - out16).max() <= 1.0


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_strided_inputs(u, dtype):
    img = noise((120, 160, 3), dtype, seed=1)
    want = u(img)
    big = np.zeros((240, 320, 3), dtype)
    big[::2, ::2] = img
    views = [
        big[::2, ::2],  # every other row and column
        np.asfortranarray(img),  # column-major
        np.ascontiguousarray(img[::-1, ::-1])[::-1, ::-1],  # negative strides
    ]
    wide = np.zeros((120, 160, 4), dtype)
    wide[..., :3] = img
    views.append(wide[..., :3])  # a channel slice
    for v in views:
        assert not v.flags["C_CONTIGUOUS"]
        assert np.array_equal(u(v), want)
    # The input is not modified.
    before = img.copy()
    u(img)
    assert np.array_equal(img, before)


def test_c_contiguous_inputs_are_read_in_place(u):
    """The engine reads a C-contiguous image in one of the library's formats from the array's
    own memory; strided images and the layouts the library has no format for are copied once
    (omniwarp._input_copies() counts the copies made before the engine reads)."""
    from omniwarp import _omniwarp

    def copies(img):
        before = _omniwarp._input_copies()
        u(img)
        return _omniwarp._input_copies() - before

    for shape, dtype in [((120, 160), np.uint8), ((120, 160, 3), np.uint8),
                         ((120, 160, 4), np.uint8), ((120, 160), np.uint16),
                         ((120, 160, 4), np.uint16), ((120, 160, 1), np.float32)]:
        img = noise(shape, dtype)
        assert img.flags["C_CONTIGUOUS"]
        assert copies(img) == 0, (shape, dtype)
    big = noise((240, 320, 3), np.uint8)
    assert copies(big[::2, ::2]) == 1
    # uint16 RGB (widened to RGBA as the CLI reads it) and float32 colour (by planes).
    assert copies(noise((120, 160, 3), np.uint16)) == 1
    assert copies(noise((120, 160, 3), np.float32)) == 1


def test_bad_images(u):
    cases = [
        (np.zeros((120, 160), np.float64), "dtype"),
        (np.zeros((120, 160), np.int32), "dtype"),
        (np.zeros((120, 160, 2), np.uint8), "2 channels"),
        (np.zeros((120,), np.uint8), "shape"),
        (np.zeros((2, 120, 160, 3), np.uint8), "shape"),
        (np.zeros((100, 160, 3), np.uint8), "calibration is for 160x120"),
        ([[0, 1], [2, 3]], "NumPy array"),
    ]
    for img, want in cases:
        with pytest.raises(ValueError, match=want):
            u(img)


@pytest.mark.parametrize(
    "kwargs, want",
    [
        (dict(bogus=1), "unknown keyword argument 'bogus'"),
        (dict(sf=-1), "sf -1: must be > 0"),
        (dict(sf=4, hfov=90), "choose one of sf, hfov/vfov, focal, k, fit/balance"),
        (dict(size=(0, 10)), "size"),
        (dict(size="big"), "size"),
        (dict(interp="magic"), "invalid value \"magic\" for interp"),
        (dict(view="fisheye"), "view"),
        (dict(k=(1, 2)), "k \"1,2\": expected 4 or 5 comma-separated numbers"),
        (dict(balance=2), "balance 2"),
        (dict(lon=(1, 2), view="perspective"), "lon does not apply to view perspective"),
        (dict(hfov=float("nan")), "hfov"),
        (dict(fill=(1, 2)), "fill"),
        (dict(size=[object(), 3]), "invalid value"),
        (dict(view_camera="cam1", view="camera"), "omniwarp.Camera"),
        (dict(method="invpol"), "kb4 camera, which has no inverse polynomial"),
    ],
)
def test_bad_view_options(small_cam, kwargs, want):
    with pytest.raises(ValueError, match=want.replace("(", r"\(").replace(")", r"\)")) as e:
        omniwarp.Undistorter(small_cam, backend="native", **kwargs)
    assert "--" not in str(e.value), "messages name keys, not the CLI's flags"


def test_bad_backend(small_cam):
    with pytest.raises(ValueError, match="unknown engine 'warp'"):
        omniwarp.Undistorter(small_cam, backend="warp")


def test_every_key_is_accepted(small_cam, cam):
    """The service's keys, each with a Python value of its kind."""
    assert set(omniwarp.VIEW_KEYS) == {
        "view", "sf", "hfov", "vfov", "focal", "k", "fit", "balance", "yaw", "pitch", "roll",
        "rotvec", "lon", "lat", "rmin", "rmax", "size", "method", "view_camera", "interp",
        "border", "fill", "max_footprint",
    }
    s = small_cam
    ok = [
        dict(sf=4.0),
        dict(hfov=120, vfov=80),
        dict(focal=50.5, yaw=10, pitch=-5, roll=2),
        dict(k=(60.0, 60.0, 48.0, 32.0), size=(96, 64)),
        dict(fit="valid"),
        dict(balance=0.5),
        dict(rotvec=[0.1, 0.0, -0.2]),
        dict(view="equirect", lon=(-90, 90), lat=(-45, 45), size=(64, 32)),
        dict(view="cylindrical", hfov=180, method="exact"),
        dict(interp="bicubic", border="replicate"),
        dict(interp="area", max_footprint=4, size=(40, 30)),
        dict(border="constant", fill=(10, 20, 30)),
        dict(fill=7, size=(32, 24), sf=None),
        dict(view="camera", view_camera=s, size=(80, 60)),
    ]
    for kw in ok:
        u = omniwarp.Undistorter(s, backend="native", **kw)
        assert u(noise((120, 160, 3), np.uint8)).ndim == 3
    pano = omniwarp.Undistorter(cam, backend="native", view="panoramic", rmin=100, rmax=700)
    assert pano.size[1] == 600
    # A numpy scalar is a number.
    assert omniwarp.Undistorter(s, backend="native", sf=np.float64(3.5)).size == (160, 120)


def test_fill_per_channel(small_cam):
    u = omniwarp.Undistorter(
        small_cam, backend="native", hfov=170, size=(64, 48), fill=(10, 20, 30, 40)
    )
    lut = u.lut()
    # Wholly outside (beyond one pixel of the edge, or no source): exactly the fill.
    m = (lut[..., 0] < -1) | (lut[..., 0] > 160) | (lut[..., 1] < -1) | (lut[..., 1] > 120)
    assert m.any(), "the wide view has pixels outside the image"
    for dtype in (np.uint8, np.uint16, np.float32):
        out = u(noise((120, 160, 4), dtype))
        for c, f in enumerate((10, 20, 30, 40)):
            assert (out[..., c][m] == f).all(), (dtype, c)


def test_lut_mask_view_json(u):
    lut = u.lut()
    assert lut.dtype == np.float32 and lut.shape == (64, 96, 2)
    mask = u.mask()
    assert mask.dtype == np.uint8 and mask.shape == (64, 96)
    inside = (
        (lut[..., 0] >= 0) & (lut[..., 0] <= 159) & (lut[..., 1] >= 0) & (lut[..., 1] <= 119)
    )
    assert np.array_equal(mask == 255, inside)
    assert set(np.unique(mask)) <= {0, 255}
    desc = json.loads(u.view_json())
    assert desc["width"] == 96 and desc["height"] == 64, desc
    assert u.size == (96, 64) and u.backend == "native" and u.engine
    assert "Undistorter" in repr(u)


def test_lut_is_cv2_remap_maps(cam, sample_bgr):
    """u.lut() goes straight into cv2.remap: x = column, y = row."""
    cv2 = pytest.importorskip("cv2")
    for interp, flag, tol in [("nearest", cv2.INTER_NEAREST, 0.0), ("bilinear", cv2.INTER_LINEAR, 1.0)]:
        u = omniwarp.Undistorter(
            cam, backend="native", view="cylindrical", hfov=150, size=(640, 320), yaw=20,
            interp=interp,
        )
        ours = u(sample_bgr).astype(np.int32)
        theirs = cv2.remap(
            sample_bgr, u.lut(), None, flag, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        ).astype(np.int32)
        inside = u.mask() == 255
        diff = np.abs(ours - theirs)[inside]
        # OpenCV's bilinear weights are fixed point (1/32 pixel); nearest rounds halves
        # differently: a tiny share of pixels may differ.
        assert (diff <= max(tol, 1.0)).mean() > 0.999, (interp, diff.max(), (diff > 1).mean())
        assert diff.mean() < 0.25, (interp, diff.mean())
        # Swapping x and y gives something else: the convention is tested, not assumed.
        swapped = cv2.remap(sample_bgr, u.lut()[..., ::-1].copy(), None, flag).astype(np.int32)
        assert np.abs(ours - swapped)[inside].mean() > 5


def test_gpu_backend_agrees_with_native(small_cam):
    """backend="gpu" (lavapipe here) within the GPU kernels' contract of the native path."""
    try:
        g = omniwarp.Undistorter(small_cam, backend="gpu", hfov=100, size=(96, 64))
    except RuntimeError as e:
        if os.environ.get("OMNIWARP_REQUIRE_GPU") == "1":
            raise
        pytest.skip(f"no GPU adapter: {e}")
    n = omniwarp.Undistorter(small_cam, backend="native", hfov=100, size=(96, 64))
    img = noise((120, 160, 3), np.uint8, seed=5)
    d = np.abs(g(img).astype(int) - n(img).astype(int))
    assert d.max() <= 2 and d.mean() < 0.1
