//! What every camera model other than OCamCalib implements: [`Lens`], in OpenCV's conventions
//! (camera axes x right, y down, z forward; pixels (u, v) = (column, row), integer = pixel
//! centre, 0-based). [`Camera`](super::Camera) wraps a validated lens and converts to the
//! library's internal axes (OCamCalib's: x along rows, y along columns, optical axis -z).

use glam::{DVec2, DVec3};

use crate::error::Result;

/// Constants a lens derives once from its parameters when it is validated ([`Lens::check`]),
/// so projection and unprojection need not recompute them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// The largest off-axis angle (radians from +z) the model can represent: beyond it a ray
    /// has no pixel (for kb4, the first root of d'(theta); for the sphere models, the bound of
    /// their validity region; for radtan, where the radial map stops increasing).
    pub max_off_axis: f64,
    /// The largest radius of the normalised (distorted) image point m = ((u - cx)/fx, ...)
    /// the inverse accepts (infinite where the model has no such bound).
    pub max_m_radius: f64,
}

/// A central camera model with a closed-form or exactly solved projection and unprojection.
///
/// Implementations hold plain public parameters (what a calibration file says) and may be
/// built with any values; [`Lens::check`] validates them. The projection methods assume a
/// lens that passed `check` and the limits it returned.
pub trait Lens: Clone + std::fmt::Debug + PartialEq + Send + Sync + 'static {
    /// The model's name (`kb4`, `radtan`, `mei`, `ucm`, `eucm`, `ds`, `fov`).
    const NAME: &'static str;

    /// Image size (width, height) in pixels.
    fn size(&self) -> (u32, u32);

    /// Checks every parameter (finite, in the model's range, a positive focal length, a
    /// non-empty image) and derives the model's limits; the error names the parameter.
    fn check(&self) -> Result<Limits>;

    /// Point in camera axes (any scale) -> pixel (u, v), or `None` outside the model's
    /// validity region (the pixel may still lie outside the image).
    fn project(&self, lim: &Limits, p: DVec3) -> Option<DVec2>;

    /// Pixel (u, v) -> unit ray in camera axes, or `None` where the model has no ray; exact
    /// to 1e-9 px where the inverse is iterative (`project(unproject(uv)) == uv`).
    fn unproject(&self, lim: &Limits, uv: DVec2) -> Option<DVec3>;

    /// The parameters as (name, value), in the order of the model's usual files
    /// (fx, fy, cx, cy first).
    fn params(&self) -> Vec<(&'static str, f64)>;

    /// The principal point (u, v): the pixel of the optical axis.
    fn principal_point(&self) -> DVec2;

    /// The same lens for images resampled by `scale` to `width` x `height`: pixel centres
    /// map by x' = scale (x + 0.5) - 0.5, focal lengths by `scale`.
    fn scaled(&self, scale: f64, width: u32, height: u32) -> Self;
}
