//! New camera matrix strategies for perspective and cylindrical views: keep everything the lens
//! sees (`All`), crop to the largest view with no empty pixel (`Valid`), or a `Balance` between
//! the two, as OpenCV's `fisheye::estimateNewCameraMatrixForUndistortRectify` does (its balance
//! interpolates the focal length linearly between the two).
//!
//! Views keep square pixels and the principal point at the centre ((W-1)/2, (H-1)/2); the
//! strategy chooses the focal length (pixels per unit of the normalised image plane, or per
//! radian of azimuth for a cylinder).

use glam::{DVec2, DVec3};

use crate::camera::{Camera, Pinhole};
use crate::error::{Error, Result};
use crate::lie::SO3;
use crate::view::{Projection, View, ViewKind};

/// Rays more than this far off the virtual camera's axis (perspective), or above or below its
/// horizon (cylindrical), cannot be kept by `Fit::All`: their image lies at or near infinity.
pub const MAX_FIT_ALL_ANGLE_DEG: f64 = 85.0;

/// Source pixels sampled along each edge of the fisheye image for `Fit::All`.
const EDGE_SAMPLES: usize = 2048;

/// Rays sampled around the angle cap of `Fit::All`.
const CAP_SAMPLES: usize = 3600;

/// The widest views `Fit::Valid` considers: a perspective of 179.8° across its larger side, a
/// cylinder of 360°. A lens that fills these is limited by them, not by its image.
pub const MAX_VALID_PERSPECTIVE_FOV_DEG: f64 = 179.8;

/// Bisection steps on log(focal) for `Fit::Valid` (2^-60 relative: far below a pixel).
const BISECTION_STEPS: usize = 60;

/// How the focal length of a perspective or cylindrical view is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Fit {
    /// Every output pixel has a source: the widest view with no empty pixel.
    #[default]
    Valid,
    /// Every fisheye pixel within [`MAX_FIT_ALL_ANGLE_DEG`] of the view's axis (or horizon)
    /// lands inside the output.
    All,
    /// `f = (1 - b) f_valid + b f_all` for b in 0..=1 (0 = `Valid`, 1 = `All`).
    Balance(f64),
}

/// Which family of view to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitKind {
    /// A pinhole with fx = fy.
    Perspective,
    /// A cylinder with fx = fy.
    Cylindrical,
}

fn build(kind: FitKind, f: f64, width: u32, height: u32, rotation: SO3) -> Result<View> {
    let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
    let view = match kind {
        FitKind::Perspective => View::pinhole(
            Pinhole {
                fx: f,
                fy: f,
                cx,
                cy,
                skew: 0.0,
            },
            width,
            height,
        )?,
        FitKind::Cylindrical => View {
            kind: ViewKind::Cylindrical {
                fx: f,
                fy: f,
                cx,
                cy,
            },
            width,
            height,
            rotation: SO3::identity(),
        },
    };
    Ok(view.rotated(rotation))
}

/// Whether every pixel on the outline of `view` has a source inside the fisheye image. The
/// mapping is continuous and one-to-one, so the inside of the outline maps inside too.
fn outline_valid(model: &Camera, view: &View) -> bool {
    let proj = model.projector();
    let (w, h) = (view.width, view.height);
    let (maxc, maxr) = (model.width() as f64 - 1.0, model.height() as f64 - 1.0);
    let outline = (0..w)
        .flat_map(|x| [(0, x), (h - 1, x)])
        .chain((0..h).flat_map(|y| [(y, 0), (y, w - 1)]));
    for (y, x) in outline {
        match view.source(&proj, Projection::Exact, y as f64, x as f64) {
            Some(p) if p.x >= 0.0 && p.y >= 0.0 && p.x <= maxc && p.y <= maxr => {}
            _ => return false,
        }
    }
    true
}

/// The focal length of the widest view of `kind` with no empty pixel.
fn focal_valid(
    model: &Camera,
    kind: FitKind,
    width: u32,
    height: u32,
    rotation: SO3,
) -> Result<f64> {
    let half = width.max(height) as f64 / 2.0;
    // From a 1° view (which must be valid) down to the widest candidate.
    let (mut narrow, mut wide) = match kind {
        FitKind::Perspective => (
            half / 0.5f64.to_radians().tan(),
            half / (MAX_VALID_PERSPECTIVE_FOV_DEG / 2.0).to_radians().tan(),
        ),
        FitKind::Cylindrical => (half / 0.5f64.to_radians(), half / std::f64::consts::PI),
    };
    if !outline_valid(model, &build(kind, narrow, width, height, rotation)?) {
        return Err(Error::param(
            "fit",
            "the view's centre is outside what the lens sees: no view without empty pixels",
        ));
    }
    if outline_valid(model, &build(kind, wide, width, height, rotation)?) {
        return Ok(wide);
    }
    for _ in 0..BISECTION_STEPS {
        let mid = (narrow * wide).sqrt();
        if outline_valid(model, &build(kind, mid, width, height, rotation)?) {
            narrow = mid;
        } else {
            wide = mid;
        }
    }
    Ok(narrow)
}

/// Rays of the fisheye pixels that bound what the lens sees: the image's edges and the rays
/// on the angle cap that land inside the image (in the virtual camera's OpenCV axes).
fn visible_outline(model: &Camera, kind: FitKind, rotation: SO3) -> Vec<DVec3> {
    let cap = MAX_FIT_ALL_ANGLE_DEG.to_radians();
    let to_cv = |ocam: DVec3| {
        let v = rotation.inverse().act(ocam);
        DVec3::new(v.y, v.x, -v.z)
    };
    let inside_cap = |cv: DVec3| match kind {
        FitKind::Perspective => cv.z > 0.0 && cv.x.hypot(cv.y).atan2(cv.z) < cap,
        FitKind::Cylindrical => cv.y.atan2(cv.x.hypot(cv.z)).abs() < cap,
    };
    let (h, w) = (model.height() as f64 - 1.0, model.width() as f64 - 1.0);
    let mut rays = vec![];
    for k in 0..=EDGE_SAMPLES {
        let t = k as f64 / EDGE_SAMPLES as f64;
        for (r, c) in [(0.0, t * w), (h, t * w), (t * h, 0.0), (t * h, w)] {
            // A border pixel beyond the model's validity region has no ray: the cap samples
            // below bound the view there.
            if let Some(cv) = model.cam2world(r, c).map(to_cv) {
                if inside_cap(cv) {
                    rays.push(cv);
                }
            }
        }
    }
    let proj = model.projector();
    for k in 0..CAP_SAMPLES {
        let az = k as f64 / CAP_SAMPLES as f64 * std::f64::consts::TAU;
        let cv = match kind {
            FitKind::Perspective => {
                DVec3::new(cap.sin() * az.cos(), cap.sin() * az.sin(), cap.cos())
            }
            // Points on the two cap circles (elevation = +-cap) at azimuth az.
            FitKind::Cylindrical => {
                let e = if k % 2 == 0 { cap } else { -cap };
                DVec3::new(e.cos() * az.sin(), e.sin(), e.cos() * az.cos())
            }
        };
        let ocam = rotation.act(DVec3::new(cv.y, cv.x, -cv.z));
        let inside = proj
            .world2cam(ocam, Projection::Exact)
            .is_some_and(|p| p.x >= 0.0 && p.y >= 0.0 && p.x <= h && p.y <= w);
        if inside {
            rays.push(cv);
        }
    }
    rays
}

/// The focal length that keeps every visible fisheye pixel (within the cap) inside the output.
fn focal_all(model: &Camera, kind: FitKind, width: u32, height: u32, rotation: SO3) -> Result<f64> {
    let rays = visible_outline(model, kind, rotation);
    // Normalised coordinates of the outline: tangent plane (perspective) or (azimuth, height).
    let extent = rays.iter().fold(DVec2::ZERO, |acc, cv| {
        let p = match kind {
            FitKind::Perspective => DVec2::new(cv.x / cv.z, cv.y / cv.z),
            FitKind::Cylindrical => DVec2::new(cv.x.atan2(cv.z), cv.y / cv.x.hypot(cv.z)),
        };
        acc.max(p.abs())
    });
    if extent.x <= 0.0 || extent.y <= 0.0 {
        return Err(Error::param(
            "fit",
            "the lens sees nothing in this direction",
        ));
    }
    // From the principal point ((W-1)/2) to the pixel area's edge (-0.5 or W-0.5) is W/2.
    Ok((width as f64 / 2.0 / extent.x).min(height as f64 / 2.0 / extent.y))
}

/// A perspective or cylindrical view of `width` x `height` looking along `rotation`, with the
/// focal length chosen by `fit`.
pub fn fit_view(
    model: &Camera,
    kind: FitKind,
    fit: Fit,
    width: u32,
    height: u32,
    rotation: SO3,
) -> Result<View> {
    // The camera is not validated again: a `Camera` is valid by construction.
    crate::image::check_size("output size", width, height)?;
    let f = match fit {
        Fit::Valid => focal_valid(model, kind, width, height, rotation)?,
        Fit::All => focal_all(model, kind, width, height, rotation)?,
        Fit::Balance(b) if (0.0..=1.0).contains(&b) => {
            let fv = focal_valid(model, kind, width, height, rotation)?;
            let fa = focal_all(model, kind, width, height, rotation)?;
            (1.0 - b) * fv + b * fa
        }
        Fit::Balance(b) => return Err(Error::param("balance", format!("{b} (must be in 0..1)"))),
    };
    build(kind, f, width, height, rotation)
}
