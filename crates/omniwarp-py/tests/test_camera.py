"""omniwarp.Camera: loading any format, properties, cam2world / world2cam, pickling."""

import math
import pickle

import numpy as np
import pytest

import omniwarp
from conftest import CALIB_DIR, SAMPLE_CALIB


def test_load_and_properties(cam):
    assert cam.model == "ocamcalib"
    assert (cam.width, cam.height) == (1600, 1600)
    assert cam.format == "ocamcalib"
    p = cam.params
    assert isinstance(p, dict) and {"xc", "yc", "c", "d", "e", "ss0", "invpol0"} <= set(p)
    assert all(isinstance(v, float) for v in p.values())
    fov = cam.fov_deg
    assert set(fov) == {"horizontal", "vertical", "diagonal", "max_off_axis"}
    assert 150 < fov["horizontal"] < 250 and fov["diagonal"] >= fov["horizontal"]
    assert "ocamcalib" in repr(cam)


def test_from_str_equals_load(cam):
    text = SAMPLE_CALIB.read_text()
    again = omniwarp.Camera.from_str(text)
    assert again.params == cam.params
    assert omniwarp.Camera.from_str(text, format="ocamcalib").width == 1600
    with pytest.raises(ValueError, match="the text is OCamCalib"):
        omniwarp.Camera.from_str(text, format="opencv")
    with pytest.raises(ValueError, match="calibration format"):
        omniwarp.Camera.from_str(text, format="nosuch")


@pytest.mark.parametrize(
    "name, model",
    [
        ("small_kb4_160x120.yml", "kb4"),
        ("small_basalt_eucm_160x120.json", "eucm"),
        ("small_kalibr_ds_160x120.yaml", "ds"),
        ("small_colmap_opencv_160x120.txt", "radtan"),
    ],
)
def test_any_format(name, model):
    c = omniwarp.Camera.load(CALIB_DIR / name)
    assert c.model == model and (c.width, c.height) == (160, 120)


def test_select_camera_and_model():
    chain = CALIB_DIR / "kalibr_models.yaml"
    a = omniwarp.Camera.load(chain)
    b = omniwarp.Camera.load(chain, camera="cam1")
    assert a.params != b.params
    with pytest.raises(ValueError, match="cam9"):
        omniwarp.Camera.load(chain, camera="cam9")
    amb = CALIB_DIR / "small_ambiguous_160x120.yml"
    assert omniwarp.Camera.load(amb, model="kb4").model == "kb4"
    assert omniwarp.Camera.load(amb, model="radtan").model == "radtan"


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match="nosuch.txt"):
        omniwarp.Camera.load(tmp_path / "nosuch.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("this is not a calibration\n")
    with pytest.raises(ValueError, match="bad.txt"):
        omniwarp.Camera.load(bad)
    with pytest.raises(ValueError):
        omniwarp.Camera.from_str("")


def test_cam2world_world2cam_round_trip(cam):
    rc = np.array([[800.0, 800.0], [100.5, 1500.25], [1234.0, 321.0]])
    rays = cam.cam2world(rc)
    assert rays.shape == (3, 3) and rays.dtype == np.float64
    assert np.allclose(np.linalg.norm(rays, axis=1), 1.0)
    back = cam.world2cam(rays * 3.0, method="exact")
    assert np.abs(back - rc).max() < 1e-6
    invpol = cam.world2cam(rays)  # the toolbox's default for OCamCalib
    assert np.abs(invpol - rc).max() < 0.5
    # OpenCV axes: pixels (u, v) = (col, row), points (y, x, -z) of the library's.
    cv = cam.cam2world(rc[:, ::-1], axes="opencv")
    assert np.array_equal(cv, np.stack([rays[:, 1], rays[:, 0], -rays[:, 2]], axis=1))
    uv = cam.world2cam(cv, method="exact", axes="opencv")
    assert np.abs(uv[:, ::-1] - rc).max() < 1e-6
    # One pixel as a (2,) array, and lists.
    assert cam.cam2world([800.0, 800.0]).shape == (1, 3)


def test_points_without_pixel_are_nan():
    pin = omniwarp.Camera.load(CALIB_DIR / "cv2_pinhole.yml")
    px = pin.world2cam(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]), axes="opencv")
    assert np.isfinite(px[0]).all() and np.isnan(px[1]).all()
    with pytest.raises(ValueError, match="invpol"):
        pin.world2cam(np.array([[0.0, 0.0, 1.0]]), method="invpol")


def test_bad_point_arrays(cam):
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        cam.cam2world(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        cam.world2cam(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="axes"):
        cam.cam2world(np.zeros((1, 2)), axes="ros")
    with pytest.raises(ValueError, match="projection method"):
        cam.world2cam(np.zeros((1, 3)), method="fast")
    with pytest.raises(ValueError):
        cam.cam2world("not numbers")


def test_pickle_camera(cam):
    again = pickle.loads(pickle.dumps(cam))
    assert again.params == cam.params and again.format == cam.format
    b = omniwarp.Camera.load(CALIB_DIR / "kalibr_models.yaml", camera="cam1")
    assert pickle.loads(pickle.dumps(b)).params == b.params
    assert not math.isnan(again.fov_deg["horizontal"])


def test_profile_plot_is_the_cli_plot(cam, cli, tmp_path):
    img = cam.profile_plot()
    assert img.shape == (1000, 1200, 3) and img.dtype == np.uint8
    # White paper, the blue lens curve and the red error curve drawn on it.
    assert (img[0, 0] == 255).all()
    assert ((img == [0, 0, 255]).all(axis=-1)).sum() > 500
    assert ((img == [255, 0, 0]).all(axis=-1)).sum() > 500
    # The very picture `omniwarp info --plot` writes (same title: the calibration's path).
    png = tmp_path / "plot.png"
    cli("info", "--calib", str(SAMPLE_CALIB), "--plot", str(png))
    cv2 = pytest.importorskip("cv2")
    from_cli = cv2.cvtColor(cv2.imread(str(png)), cv2.COLOR_BGR2RGB)
    assert np.array_equal(img, from_cli)


def test_profile_plot_needs_an_inverse_polynomial():
    kb4 = omniwarp.Camera.load(CALIB_DIR / "small_kb4_160x120.yml")
    with pytest.raises(ValueError, match="no inverse polynomial"):
        kb4.profile_plot()
