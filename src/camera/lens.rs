//! What every camera model other than OCamCalib implements: [`Lens`], in OpenCV's conventions
//! (camera axes x right, y down, z forward; pixels (u, v) = (column, row), integer = pixel
//! centre, 0-based). [`Camera`](super::Camera) wraps a validated lens and converts to the
//! library's internal axes (OCamCalib's: x along rows, y along columns, optical axis -z).

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use crate::error::{Error, Result};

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

/// Checks what every lens shares: a non-empty image, finite focal lengths > 0 and a finite
/// principal point; the error names the parameter.
pub(crate) fn check_intrinsics(size: (u32, u32), fx: f64, fy: f64, cx: f64, cy: f64) -> Result<()> {
    if size.0 == 0 {
        return Err(Error::param("width", format!("{} (must be > 0)", size.0)));
    }
    if size.1 == 0 {
        return Err(Error::param("height", format!("{} (must be > 0)", size.1)));
    }
    for (name, v) in [("fx", fx), ("fy", fy)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::param(name, format!("{v} (must be finite and > 0)")));
        }
    }
    for (name, v) in [("cx", cx), ("cy", cy)] {
        finite(name, v)?;
    }
    Ok(())
}

/// `v`, or an error naming `name` when it is not finite.
pub(crate) fn finite(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::param(name, format!("{v} (must be finite)")))
    }
}

/// `v`, or an error naming `name` when it is not in `[lo, hi]`.
pub(crate) fn in_range(name: &'static str, v: f64, lo: f64, hi: f64) -> Result<f64> {
    if v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(Error::param(name, format!("{v} (must be in [{lo}, {hi}])")))
    }
}

/// The [`Lens`] members that every model over `width`, `height`, `fx`, `fy`, `cx`, `cy` fields
/// writes alike: `size`, `principal_point`, and `scaled` (the focal lengths and the fields
/// named, such as `skew`, times the scale; the centre by [`scaled_centre`]; every other field
/// kept).
macro_rules! intrinsic_members {
    ($($times_scale:ident),*) => {
        fn size(&self) -> (u32, u32) {
            (self.width, self.height)
        }

        fn principal_point(&self) -> glam::DVec2 {
            glam::DVec2::new(self.cx, self.cy)
        }

        fn scaled(&self, scale: f64, width: u32, height: u32) -> Self {
            use $crate::camera::lens::scaled_centre;
            Self {
                width,
                height,
                fx: self.fx * scale,
                fy: self.fy * scale,
                cx: scaled_centre(self.cx, scale),
                cy: scaled_centre(self.cy, scale),
                $($times_scale: self.$times_scale * scale,)*
                ..self.clone()
            }
        }
    };
}
pub(crate) use intrinsic_members;

/// A lens struct `$ty` from its `(width, height, fx, fy, cx, cy)` and its other fields:
/// `lens_struct!(Ucm, (w, h, fx, fy, cx, cy), { alpha: 0.6 })`.
macro_rules! lens_struct {
    ($ty:ident, $intrinsics:expr, { $($field:ident $(: $value:expr)?),* $(,)? }) => {{
        let (width, height, fx, fy, cx, cy) = $intrinsics;
        $ty { width, height, fx, fy, cx, cy, $($field $(: $value)?),* }
    }};
}
pub(crate) use lens_struct;

/// `fx`, `fy`, `cx`, `cy` by name, then `rest`: the start of every model's [`Lens::params`].
pub(crate) fn named_intrinsics<const N: usize>(
    [fx, fy, cx, cy]: [f64; 4],
    rest: [(&'static str, f64); N],
) -> Vec<(&'static str, f64)> {
    let mut v = vec![("fx", fx), ("fy", fy), ("cx", cx), ("cy", cy)];
    v.extend(rest);
    v
}

/// A principal point coordinate for images resampled by `scale`: pixel centres map by
/// x' = scale (x + 0.5) - 0.5.
#[inline]
pub(crate) fn scaled_centre(c: f64, scale: f64) -> f64 {
    scale * (c + 0.5) - 0.5
}

/// The polynomial `p[0] + p[1] t + p[2] t^2 + ...` at `t` (Horner).
#[inline]
pub(crate) fn poly_eval(p: &[f64], t: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, &c| acc * t + c)
}

/// The smallest root of the polynomial `p` (coefficients from the constant term up, at most
/// [`MAX_POLY_LEN`] of them) in `(0, hi]`, for a `p` with `p(0) > 0`: the first `t` where `p`
/// reaches zero, to the last bit the bisection can resolve. `hi` may be infinite (Cauchy's
/// bound on the roots is used). Roots are isolated exactly between the real roots of the
/// derivatives, so a dip below zero between two samples cannot be missed.
pub(crate) fn first_positive_root(p: &[f64], hi: f64) -> Option<f64> {
    let p = trim(p);
    if p.len() < 2 {
        return None;
    }
    let hi = if hi.is_finite() { hi } else { cauchy_bound(p) };
    let mut crit = [0.0; MAX_POLY_LEN];
    let n = roots_in(&derivative(p), 0.0, hi, &mut crit);
    let mut a = 0.0;
    for &b in crit[..n].iter().chain(std::iter::once(&hi)) {
        if poly_eval(p, b) <= 0.0 {
            return Some(bisect(p, a, b));
        }
        a = b;
    }
    None
}

/// The most coefficients [`first_positive_root`] takes (degree 7).
pub(crate) const MAX_POLY_LEN: usize = 8;

fn trim(p: &[f64]) -> &[f64] {
    let n = p.iter().rposition(|&c| c != 0.0).map_or(0, |i| i + 1);
    &p[..n.min(MAX_POLY_LEN)]
}

fn derivative(p: &[f64]) -> ([f64; MAX_POLY_LEN], usize) {
    let mut d = [0.0; MAX_POLY_LEN];
    for (i, &c) in p.iter().enumerate().skip(1) {
        d[i - 1] = c * i as f64;
    }
    (d, p.len().saturating_sub(1))
}

fn cauchy_bound(p: &[f64]) -> f64 {
    let lead = p[p.len() - 1].abs();
    let m = p[..p.len() - 1]
        .iter()
        .fold(0.0f64, |m, &c| m.max(c.abs() / lead));
    (1.0 + m).min(1e200)
}

/// The distinct real roots of `p` (a derivative as `derivative` returns it) in `(lo, hi)`,
/// ascending, written to `out`; returns how many.
fn roots_in(
    (d, len): &([f64; MAX_POLY_LEN], usize),
    lo: f64,
    hi: f64,
    out: &mut [f64; MAX_POLY_LEN],
) -> usize {
    let p = trim(&d[..*len]);
    if p.len() < 2 {
        return 0;
    }
    let mut crit = [0.0; MAX_POLY_LEN];
    let nc = roots_in(&derivative(p), lo, hi, &mut crit);
    let mut n = 0;
    let mut a = lo;
    for &b in crit[..nc].iter().chain(std::iter::once(&hi)) {
        // p is monotonic on [a, b].
        let (fa, fb) = (poly_eval(p, a), poly_eval(p, b));
        if fb == 0.0 && b < hi {
            out[n] = b;
            n += 1;
        } else if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            out[n] = bisect(p, a, b);
            n += 1;
        }
        a = b;
    }
    n
}

/// A root of `p` in `[a, b]` where `p(a)` and `p(b)` differ in sign (or `p(b) == 0`), by
/// bisection until the interval cannot shrink.
fn bisect(p: &[f64], mut a: f64, mut b: f64) -> f64 {
    let fa_pos = poly_eval(p, a) > 0.0;
    loop {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            return b;
        }
        let fm = poly_eval(p, m);
        if fm == 0.0 {
            return m;
        }
        if (fm > 0.0) == fa_pos {
            a = m;
        } else {
            b = m;
        }
    }
}
