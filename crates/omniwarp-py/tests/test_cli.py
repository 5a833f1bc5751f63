"""Results equal to the CLI's (0 levels) for the same camera, view, engine and decoded pixels,
and undistort_files with the CLI's batch semantics."""

import os
import shutil

import numpy as np
import pytest

import omniwarp
from conftest import CALIB_DIR, SAMPLE_CALIB, noise

cv2 = pytest.importorskip("cv2")

# (Python keyword arguments, the same as CLI flags)
CASES = [
    ({}, []),
    (dict(view="cylindrical", hfov=150, size=(640, 240), yaw=10),
     ["--view", "cylindrical", "--hfov", "150", "--size", "640x240", "--yaw", "10"]),
    (dict(view="equirect", size=(512, 256), lat=(-60, 60)),
     ["--view", "equirect", "--size", "512x256", "--lat=-60,60"]),
    (dict(k=(300, 300, 320, 240), size=(640, 480), rotvec=(0.1, -0.2, 0.05), interp="bicubic",
          border="replicate"),
     ["--k", "300,300,320,240", "--size", "640x480", "--rotvec=0.1,-0.2,0.05",
      "--interp", "bicubic", "--border", "replicate"]),
    (dict(sf=3, method="exact", fill=(0, 128, 255), interp="nearest"),
     ["--sf", "3", "--method", "exact", "--fill", "0,128,255", "--interp", "nearest"]),
    (dict(fit="valid", size=(400, 300)), ["--fit", "valid", "--size", "400x300"]),
    # A thumbnail: the area filter where the view minifies the lens.
    (dict(size=(160, 120), interp="area", max_footprint=8),
     ["--size", "160x120", "--interp", "area", "--max-footprint", "8"]),
]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, sample_bgr):
    d = tmp_path_factory.mktemp("in")
    paths = {}
    rgb = d / "rgb.png"
    cv2.imwrite(str(rgb), sample_bgr)
    paths["rgb"] = rgb
    gray = d / "gray16.png"
    g = cv2.cvtColor(sample_bgr, cv2.COLOR_BGR2GRAY).astype(np.uint16) * 257
    cv2.imwrite(str(gray), g)
    paths["gray16"] = gray
    rgba = d / "rgba.png"
    cv2.imwrite(str(rgba), np.dstack([sample_bgr, noise((1600, 1600), np.uint8)]))
    paths["rgba"] = rgba
    return paths


def read(path):
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img is not None, path
    return img


@pytest.mark.parametrize("case", range(len(CASES)))
def test_equal_to_cli(cli, cam, inputs, tmp_path, case):
    kwargs, flags = CASES[case]
    u = omniwarp.Undistorter(cam, backend="native", **kwargs)
    names = ["rgb"] if case else ["rgb", "gray16", "rgba"]
    for name in names:
        src = inputs[name]
        out = tmp_path / f"{name}.png"
        cli("undistort", "--calib", SAMPLE_CALIB, src, "-o", out, "--backend", "native", *flags)
        want = read(out)
        got = u(read(src))
        assert got.dtype == want.dtype and got.shape == want.shape, (name, got.shape, want.shape)
        assert np.array_equal(got, want), (name, np.abs(got.astype(int) - want).max())


def test_equal_to_cli_reference_and_other_models(cli, tmp_path):
    kb4 = CALIB_DIR / "small_kb4_160x120.yml"
    img = noise((120, 160, 3), np.uint8, seed=9)
    src = tmp_path / "small.png"
    cv2.imwrite(str(src), img)
    for backend in ("cpu", "native"):
        out = tmp_path / f"out_{backend}.png"
        cli("undistort", "--calib", kb4, src, "-o", out, "--backend", backend,
            "--hfov", "120", "--size", "96x64")
        u = omniwarp.Undistorter(omniwarp.Camera.load(kb4), backend=backend, hfov=120,
                                 size=(96, 64))
        assert np.array_equal(u(read(src)), read(out)), backend


def test_equal_to_cli_on_gpu(cli, cam, inputs, tmp_path):
    try:
        u = omniwarp.Undistorter(cam, backend="gpu", view="cylindrical", hfov=150,
                                 size=(640, 240))
    except RuntimeError as e:
        if os.environ.get("OMNIWARP_REQUIRE_GPU") == "1":
            raise
        pytest.skip(f"no GPU adapter: {e}")
    out = tmp_path / "gpu.png"
    cli("undistort", "--calib", SAMPLE_CALIB, inputs["rgb"], "-o", out, "--backend", "gpu",
        "--view", "cylindrical", "--hfov", "150", "--size", "640x240")
    assert np.array_equal(u(read(inputs["rgb"])), read(out))


def test_view_json_and_mask_equal_to_cli(cli, cam, inputs, tmp_path):
    flags = ["--view", "cylindrical", "--hfov", "150", "--size", "640x240"]
    u = omniwarp.Undistorter(cam, backend="native", view="cylindrical", hfov=150, size=(640, 240))
    cli("undistort", "--calib", SAMPLE_CALIB, inputs["rgb"], "-o", tmp_path / "o.png",
        "--backend", "native", "--mask-out", tmp_path / "mask.png",
        "--view-json", tmp_path / "view.json", *flags)
    assert np.array_equal(u.mask(), read(tmp_path / "mask.png"))
    assert u.view_json().strip() == (tmp_path / "view.json").read_text().strip()


def test_undistort_files_like_the_cli_batch(cli, cam, inputs, tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("rgb", "gray16", "rgba"):
        shutil.copy(inputs[name], src / f"{name}.png")
    (src / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    cv2.imwrite(str(src / "small.png"), noise((100, 100, 3), np.uint8))
    (src / "notes.txt").write_text("not an image")

    out = tmp_path / "py"
    report = omniwarp.undistort_files([src], out, cam, backend="native", view="cylindrical",
                                      hfov=150, size=(640, 240))
    assert sorted(os.path.basename(p) for p in report["written"]) == [
        "gray16.png", "rgb.png", "rgba.png"]
    failed = dict((os.path.basename(p), why) for p, why in report["failed"])
    assert set(failed) == {"broken.png", "small.png"}, failed
    assert "100x100" in failed["small.png"] and "1600x1600" in failed["small.png"]
    # Written whole or not at all: no output for a failed input, no temporary file left.
    assert sorted(os.listdir(out)) == ["gray16.png", "rgb.png", "rgba.png"]

    cli_out = tmp_path / "cli"
    r = cli("undistort", "--calib", SAMPLE_CALIB, src, "--out-dir", cli_out, "--backend", "native",
            "--view", "cylindrical", "--hfov", "150", "--size", "640x240", check=False)
    assert r.returncode != 0, "the CLI reports the failed files with a non-zero exit"
    assert sorted(os.listdir(cli_out)) == sorted(os.listdir(out))
    for name in os.listdir(out):
        assert np.array_equal(read(out / name), read(cli_out / name)), name
    for bad in ("broken.png", "small.png"):
        assert bad in r.stderr

    # Files as a list and a pattern, another format; an output may not replace an input.
    rep = omniwarp.undistort_files([str(src / "rgb.png"), str(src / "gray*.png")], out, cam,
                                   backend="native", format="tiff", sf=4)
    assert sorted(os.path.basename(p) for p in rep["written"]) == ["gray16.tiff", "rgb.tiff"]
    rep = omniwarp.undistort_files(str(src / "rgb.png"), src, cam, backend="native")
    assert rep["written"] == [] and "overwrite an input" in rep["failed"][0][1]
    with pytest.raises(ValueError, match="unknown keyword argument"):
        omniwarp.undistort_files([src], out, cam, bogus=1)
    with pytest.raises(ValueError, match="format"):
        omniwarp.undistort_files([src], out, cam, format="gif")
