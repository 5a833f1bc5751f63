"""Type stubs of the native module omniwarp._omniwarp (re-exported by omniwarp)."""

from os import PathLike
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str
#: The keyword arguments of Undistorter and undistort_files: the service's query keys.
VIEW_KEYS: List[str]

_Path = Union[str, "PathLike[str]"]
_Axes = Literal["ocamcalib", "opencv"]
_Method = Literal["invpol", "exact"]
_Backend = Literal["auto", "gpu", "native", "cpu"]
_Image = Union[npt.NDArray[np.uint8], npt.NDArray[np.uint16], npt.NDArray[np.float32]]
_Number = Union[int, float]

class Camera:
    """A validated calibration of any supported model, from any supported format."""

    @classmethod
    def load(cls, path: _Path, camera: Optional[str] = None, model: Optional[str] = None) -> "Camera":
        """Reads a calibration file (format told from the content); ValueError on a bad file."""
    @classmethod
    def from_str(
        cls,
        text: str,
        format: Optional[
            Literal["ocamcalib", "opencv", "kalibr", "basalt", "ros", "colmap", "matlab"]
        ] = None,
        camera: Optional[str] = None,
        model: Optional[str] = None,
    ) -> "Camera":
        """Parses calibration text; `format`, when given, must be what the text is."""
    @property
    def model(self) -> str:
        """ocamcalib, kb4, radtan, mei, ucm, eucm, ds or fov."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def params(self) -> Dict[str, float]:
        """The parameters by name."""
    @property
    def fov_deg(self) -> Dict[str, float]:
        """horizontal, vertical, diagonal, max_off_axis (degrees)."""
    @property
    def format(self) -> str:
        """The calibration format the text was read as."""
    def cam2world(
        self, pixels: npt.ArrayLike, axes: _Axes = "ocamcalib"
    ) -> npt.NDArray[np.float64]:
        """(N, 2) pixels -> (N, 3) unit rays; NaN rows where the model has no ray."""
    def world2cam(
        self,
        points: npt.ArrayLike,
        method: Optional[_Method] = None,
        axes: _Axes = "ocamcalib",
    ) -> npt.NDArray[np.float64]:
        """(N, 3) points -> (N, 2) pixels; NaN rows where the lens cannot see the point."""
    def profile_plot(self) -> npt.NDArray[np.uint8]:
        """`omniwarp info --plot`'s picture, uint8 (1000, 1200, 3) RGB; OCamCalib only."""

class Undistorter:
    """One camera, one view and one set of sampling options on one engine, for many images."""

    def __init__(
        self,
        camera: Camera,
        backend: _Backend = "auto",
        *,
        view: Optional[Literal["perspective", "cylindrical", "equirect", "panoramic", "camera"]] = ...,
        sf: Optional[_Number] = ...,
        hfov: Optional[_Number] = ...,
        vfov: Optional[_Number] = ...,
        focal: Optional[_Number] = ...,
        k: Optional[Sequence[_Number]] = ...,
        fit: Optional[Literal["valid", "all"]] = ...,
        balance: Optional[_Number] = ...,
        yaw: Optional[_Number] = ...,
        pitch: Optional[_Number] = ...,
        roll: Optional[_Number] = ...,
        rotvec: Optional[Sequence[_Number]] = ...,
        lon: Optional[Sequence[_Number]] = ...,
        lat: Optional[Sequence[_Number]] = ...,
        rmin: Optional[_Number] = ...,
        rmax: Optional[_Number] = ...,
        size: Optional[Tuple[int, int]] = ...,
        method: Optional[_Method] = ...,
        view_camera: Optional[Camera] = ...,
        interp: Optional[Literal["nearest", "bilinear", "bicubic", "area"]] = ...,
        border: Optional[Literal["constant", "replicate", "reflect", "transparent"]] = ...,
        fill: Optional[Union[_Number, Sequence[_Number]]] = ...,
        max_footprint: Optional[_Number] = ...,
    ) -> None: ...
    def __call__(self, image: _Image) -> _Image:
        """Same as undistort."""
    def undistort(self, image: _Image) -> _Image:
        """(H, W) or (H, W, C) uint8/uint16/float32 -> a new array of the view's size."""
    def lut(self) -> npt.NDArray[np.float32]:
        """(H, W, 2) float32 (x=col, y=row) maps for cv2.remap(img, lut, None, ...)."""
    def mask(self) -> npt.NDArray[np.uint8]:
        """(H, W) uint8: 255 where the output pixel has a source inside the image."""
    def view_json(self) -> str:
        """The view as JSON (the CLI's --view-json)."""
    @property
    def engine(self) -> str: ...
    @property
    def backend(self) -> str: ...
    @property
    def camera(self) -> Camera: ...
    @property
    def size(self) -> Tuple[int, int]:
        """The output (width, height)."""

class BatchReport(TypedDict):
    written: List[str]
    failed: List[Tuple[str, str]]

def undistort_files(
    inputs: Union[_Path, Sequence[_Path]],
    out_dir: _Path,
    camera: Camera,
    backend: _Backend = "auto",
    format: Literal["png", "jpeg", "tiff"] = "png",
    allow_truncated: bool = False,
    **view: Any,
) -> BatchReport:
    """The CLI's batch: outputs written atomically, bad files in report["failed"]."""

def _input_copies() -> int:
    """How many input images were copied before the engine read them (a test hook, not an
    API): C-contiguous images in one of the library's formats are read in place."""
    ...
