//! Multi-camera rigs: fisheye cameras with their poses in the vehicle frame, composed into one
//! output surface seen by all of them: a bird's-eye view of the ground plane or a 360° surround
//! panorama.
//!
//! Frames: the vehicle frame is forward-left-up (x forward, y left, z up, metres). A camera's
//! pose is a [`CameraPose`]: a point P_V in the vehicle frame goes to the camera frame by the
//! vehicle-to-camera motion, P_C = R P_V + t, whose inverse is (Rᵀ, −Rᵀ t); camera
//! coordinates are OCamCalib axes (x down the rows, y along the columns, optical axis −z). The
//! rig file ([`file`]) also takes poses in OpenCV or forward-left-up camera axes and converts.
//!
//! Per output pixel the transform chain is written once: the surface point P_V
//! ([`OutputSurface::point`]) -> P_C = R P_V + t -> world2cam -> (col, row) and a blend weight
//! ([`RigCamera::source`]; its WGSL twin is `shaders/common/rig.wgsl`). Each camera's image is
//! sampled through its map, and the output is Σ wᵢ sᵢ / Σ wᵢ over the cameras that see the
//! point ([`blend`]).
//!
//! ```
//! use omniwarp::rig::{Birdseye, OutputSurface};
//! // A 10 m x 8 m patch of the ground (z = 0) at 20 px/m: 160 x 200 pixels, forward at the top.
//! let s = OutputSurface::Birdseye(Birdseye::with_resolution(0.0, [-5.0, 5.0], [-4.0, 4.0], 20.0)?);
//! assert_eq!(s.size(), (160, 200));
//! let p = s.point(0.0, 0.0); // top left: front left corner
//! assert!((p.x - (5.0 - 0.025)).abs() < 1e-12 && (p.y - (4.0 - 0.025)).abs() < 1e-12);
//! # Ok::<(), omniwarp::Error>(())
//! ```

use glam::{DVec2, DVec3};

use crate::camera::{Camera, Projector};
use crate::error::{Error, Result};
use crate::image::{check_size, quantize, ImageBuf, RemapLut, SampleOptions, NO_SOURCE};
use crate::lie::CameraPose;
use crate::view::Projection;

mod spec;
pub use spec::{BirdseyeSpec, SurfaceKind, SurroundSpec};

/// One camera of a rig.
#[derive(Debug, Clone)]
pub struct RigCamera {
    /// Its name (unique in the rig).
    pub name: String,
    /// Its calibration.
    pub model: Camera,
    /// Vehicle -> camera (OCamCalib axes): P_C = R P_V + t.
    pub pose: CameraPose,
    /// The largest off-axis angle (radians) it contributes: the image circle of a fisheye
    /// whose circle is inside the frame, or the calibration's field of view.
    pub max_off_axis: f64,
}

impl RigCamera {
    /// A camera that contributes its calibration's whole field of view.
    pub fn new(name: impl Into<String>, model: Camera, pose: CameraPose) -> Result<RigCamera> {
        // The camera is not validated again: a `Camera` is valid by construction.
        let max_off_axis = model.field_of_view().max_off_axis_deg.to_radians();
        Ok(RigCamera {
            name: name.into(),
            model,
            pose,
            max_off_axis,
        })
    }

    /// The fisheye pixel (col, row) that shows the vehicle-frame point `p_vehicle`, and its
    /// blend weight ([`camera_weight`]); `None` where the camera does not see it (off-axis
    /// angle at or beyond [`max_off_axis`](Self::max_off_axis), no exact projection, outside
    /// the pixel-centre rectangle). `proj` is `self.model.projector()`, built once.
    pub fn source(
        &self,
        proj: &Projector<'_>,
        p_vehicle: DVec3,
        projection: Projection,
        blend: &BlendOptions,
    ) -> Option<(DVec2, f64)> {
        let p = self.pose.vehicle_point_to_camera(p_vehicle);
        let off_axis = p.x.hypot(p.y).atan2(-p.z);
        // NaN (a non-finite point) fails the comparison too.
        if off_axis.partial_cmp(&self.max_off_axis) != Some(std::cmp::Ordering::Less) {
            return None;
        }
        let px = proj.world2cam(p, projection)?;
        let (h, w) = (
            f64::from(self.model.height()) - 1.0,
            f64::from(self.model.width()) - 1.0,
        );
        let edge = px.x.min(h - px.x).min(px.y).min(w - px.y);
        let weight = camera_weight(edge, off_axis, self.max_off_axis, blend);
        (weight > 0.0).then_some((DVec2::new(px.y, px.x), weight))
    }
}

/// How the cameras' contributions are weighted where they overlap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlendOptions {
    /// Width (source pixels) of the ramp from 0 at the image border to 1 inside.
    pub feather_px: f64,
    /// Exponent of the off-axis preference (1 − θ / θ_max)^p: larger, narrower overlaps.
    pub angle_power: f64,
}

impl Default for BlendOptions {
    fn default() -> Self {
        BlendOptions {
            feather_px: 16.0,
            angle_power: 4.0,
        }
    }
}

impl BlendOptions {
    /// Checks that both parameters are finite and positive.
    pub fn validate(&self) -> Result<()> {
        for (what, v) in [
            ("blend feather_px", self.feather_px),
            ("blend angle_power", self.angle_power),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::param(what, format!("{v} (must be > 0)")));
            }
        }
        Ok(())
    }
}

/// The smooth ramp 3x² − 2x³ of x clamped to [0, 1].
pub fn smooth_ramp(x: f64) -> f64 {
    let t = x.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The blend weight of a camera for a point it sees at `edge_px` pixels inside its image's
/// pixel-centre rectangle, `off_axis` radians from its optical axis: the border ramp
/// `smooth_ramp(edge_px / feather_px)` times the preference `(1 − off_axis / max_off_axis)^p`
/// for the camera that sees it nearest its axis. Zero at the image border and at the edge of
/// the field of view, so the blend is continuous where a camera's coverage ends.
pub fn camera_weight(edge_px: f64, off_axis: f64, max_off_axis: f64, blend: &BlendOptions) -> f64 {
    let angular = (1.0 - off_axis / max_off_axis).max(0.0);
    smooth_ramp(edge_px / blend.feather_px) * angular.powf(blend.angle_power)
}

/// The ground plane z = const of the vehicle frame seen from above: row 0 at the front
/// (x = x_max), column 0 on the left (y = y_max), pixel centres at (i + 0.5) and (j + 0.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Birdseye {
    /// Height of the ground plane in the vehicle frame (metres).
    pub z: f64,
    /// Forward extent [x_min, x_max] (metres).
    pub x: [f64; 2],
    /// Lateral extent [y_min, y_max] (metres; y > 0 is left).
    pub y: [f64; 2],
    /// Output width (pixels along y).
    pub width: u32,
    /// Output height (pixels along x).
    pub height: u32,
}

fn check_range(what: &'static str, r: [f64; 2]) -> Result<()> {
    if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
        return Err(Error::param(
            what,
            format!("[{}, {}] (need finite min < max)", r[0], r[1]),
        ));
    }
    Ok(())
}

impl Birdseye {
    /// The patch `x` x `y` of the plane at height `z`, in `width` x `height` pixels.
    pub fn new(z: f64, x: [f64; 2], y: [f64; 2], width: u32, height: u32) -> Result<Birdseye> {
        if !z.is_finite() {
            return Err(Error::param("birdseye z", format!("{z} is not finite")));
        }
        check_range("birdseye x", x)?;
        check_range("birdseye y", y)?;
        check_size("birdseye size", width, height)?;
        Ok(Birdseye {
            z,
            x,
            y,
            width,
            height,
        })
    }

    /// The same patch at `pixels_per_metre` (the size rounded to whole pixels).
    pub fn with_resolution(
        z: f64,
        x: [f64; 2],
        y: [f64; 2],
        pixels_per_metre: f64,
    ) -> Result<Birdseye> {
        if !(pixels_per_metre.is_finite() && pixels_per_metre > 0.0) {
            return Err(Error::param(
                "birdseye pixels_per_metre",
                format!("{pixels_per_metre} (must be > 0)"),
            ));
        }
        check_range("birdseye x", x)?;
        check_range("birdseye y", y)?;
        let side = |r: [f64; 2]| ((r[1] - r[0]) * pixels_per_metre).round().max(1.0);
        let (w, h) = (side(y), side(x));
        if w > f64::from(crate::image::MAX_SIDE) || h > f64::from(crate::image::MAX_SIDE) {
            return Err(Error::param(
                "birdseye size",
                format!("{w}x{h} pixels at {pixels_per_metre} px/m is too large"),
            ));
        }
        Birdseye::new(z, x, y, w as u32, h as u32)
    }
}

/// How a surround panorama lays the directions around its centre out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SurroundProjection {
    /// Azimuth along the columns, elevation along the rows (a sphere of the given radius).
    #[default]
    Equirect,
    /// Azimuth along the columns, height on a vertical cylinder of the given radius along the
    /// rows (rows linear in tan(elevation)).
    Cylindrical,
}

crate::names::spelled_enum!(SurroundProjection, "surround projection", {
    Equirect => "equirect",
    Cylindrical => "cylindrical",
});

/// A 360° (or narrower) panorama around a point of the vehicle, projected onto a sphere or
/// cylinder of `radius` metres, so that cameras at different positions agree exactly for
/// scene points on that surface. Column j is the azimuth ψ = lon_min + (j + 0.5) Δ, measured
/// from forward (+x) and positive to the right (turning clockwise seen from above, so the
/// panorama reads left to right as one turns right; ψ = 0 at the centre column of the default
/// range); row 0 is the top (elevation lat_max).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surround {
    /// Sphere or cylinder.
    pub projection: SurroundProjection,
    /// The centre of the surface in the vehicle frame (metres).
    pub centre: DVec3,
    /// The surface's radius (metres).
    pub radius: f64,
    /// Azimuth range [left edge, right edge] (radians).
    pub lon: [f64; 2],
    /// Elevation range [bottom, top] (radians; within ±90° for the cylinder).
    pub lat: [f64; 2],
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
}

/// The default radius of the surround surface (metres): the distance at which a typical
/// street scene (kerbs, cars, facades) sits around a car, where the composite is seamless.
pub const DEFAULT_SURROUND_RADIUS_M: f64 = 10.0;

impl Surround {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        if !(self.centre.is_finite()) {
            return Err(Error::param("surround centre", "not finite"));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::param(
                "surround radius",
                format!("{} (must be > 0)", self.radius),
            ));
        }
        check_range("surround lon", self.lon)?;
        check_range("surround lat", self.lat)?;
        let half_pi = std::f64::consts::FRAC_PI_2;
        let lat_limit = match self.projection {
            SurroundProjection::Equirect => half_pi,
            // tan(±90°) is infinite: the cylinder stops short of the poles.
            SurroundProjection::Cylindrical => half_pi - 1e-3,
        };
        if self.lat[0] < -lat_limit || self.lat[1] > lat_limit {
            return Err(Error::param(
                "surround lat",
                format!(
                    "[{:.3}, {:.3}] degrees exceeds ±{:.3} for the {:?} projection",
                    self.lat[0].to_degrees(),
                    self.lat[1].to_degrees(),
                    lat_limit.to_degrees(),
                    self.projection
                ),
            ));
        }
        if self.lon[1] - self.lon[0] > 2.0 * std::f64::consts::PI + 1e-9 {
            return Err(Error::param("surround lon", "spans more than 360 degrees"));
        }
        check_size("surround size", self.width, self.height)
    }
}

/// An output of a rig: what 3-D point of the vehicle frame every output pixel shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputSurface {
    /// The ground plane seen from above.
    Birdseye(Birdseye),
    /// A panorama around a point of the vehicle.
    Surround(Surround),
}

impl OutputSurface {
    /// (width, height) in pixels.
    pub fn size(&self) -> (u32, u32) {
        match self {
            OutputSurface::Birdseye(b) => (b.width, b.height),
            OutputSurface::Surround(s) => (s.width, s.height),
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            OutputSurface::Birdseye(b) => {
                Birdseye::new(b.z, b.x, b.y, b.width, b.height).map(|_| ())
            }
            OutputSurface::Surround(s) => s.validate(),
        }
    }

    /// The vehicle-frame point shown by output pixel (row, col) (pixel centres at integers).
    pub fn point(&self, row: f64, col: f64) -> DVec3 {
        let (row, col) = (row + 0.5, col + 0.5);
        match self {
            OutputSurface::Birdseye(b) => DVec3::new(
                b.x[1] - row * (b.x[1] - b.x[0]) / f64::from(b.height),
                b.y[1] - col * (b.y[1] - b.y[0]) / f64::from(b.width),
                b.z,
            ),
            OutputSurface::Surround(s) => {
                let psi = s.lon[0] + col * (s.lon[1] - s.lon[0]) / f64::from(s.width);
                let (sp, cp) = psi.sin_cos();
                let d = match s.projection {
                    SurroundProjection::Equirect => {
                        let lat = s.lat[1] - row * (s.lat[1] - s.lat[0]) / f64::from(s.height);
                        let (sl, cl) = lat.sin_cos();
                        DVec3::new(cl * cp, -cl * sp, sl)
                    }
                    SurroundProjection::Cylindrical => {
                        let (h0, h1) = (s.lat[0].tan(), s.lat[1].tan());
                        DVec3::new(cp, -sp, h1 - row * (h1 - h0) / f64::from(s.height))
                    }
                };
                s.centre + s.radius * d
            }
        }
    }
}

/// A rig: its cameras, the outputs its file describes, and how overlaps blend.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The cameras, in the file's order (the order images are given in).
    pub cameras: Vec<RigCamera>,
    /// The bird's-eye output, when the file has one (or [`Rig::default_birdseye`]).
    pub birdseye: Option<Birdseye>,
    /// The surround output, when the file has one (or [`Rig::default_surround`]).
    pub surround: Option<Surround>,
    /// Blend weights.
    pub blend: BlendOptions,
}

/// Margin (metres) around the cameras of the default bird's-eye extent.
pub const DEFAULT_BIRDSEYE_MARGIN_M: f64 = 5.0;
/// Default bird's-eye resolution (pixels per metre).
pub const DEFAULT_PIXELS_PER_METRE: f64 = 40.0;
/// Default surround resolution (pixels per degree).
pub const DEFAULT_PIXELS_PER_DEGREE: f64 = 4.0;

impl Rig {
    /// The mean of the camera centres in the vehicle frame (the default surround centre).
    pub fn camera_centroid(&self) -> DVec3 {
        let n = self.cameras.len().max(1) as f64;
        self.cameras
            .iter()
            .map(|c| c.pose.camera_centre_in_vehicle())
            .sum::<DVec3>()
            / n
    }

    /// The ground z = 0 over the cameras' footprint plus [`DEFAULT_BIRDSEYE_MARGIN_M`], at
    /// [`DEFAULT_PIXELS_PER_METRE`].
    pub fn default_birdseye(&self) -> Result<Birdseye> {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for c in &self.cameras {
            let p = c.pose.camera_centre_in_vehicle();
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let m = DEFAULT_BIRDSEYE_MARGIN_M;
        Birdseye::with_resolution(
            0.0,
            [lo.x - m, hi.x + m],
            [lo.y - m, hi.y + m],
            DEFAULT_PIXELS_PER_METRE,
        )
    }

    /// A full equirectangular sphere of [`DEFAULT_SURROUND_RADIUS_M`] around the camera
    /// centroid, at [`DEFAULT_PIXELS_PER_DEGREE`].
    pub fn default_surround(&self) -> Surround {
        let pi = std::f64::consts::PI;
        Surround {
            projection: SurroundProjection::Equirect,
            centre: self.camera_centroid(),
            radius: DEFAULT_SURROUND_RADIUS_M,
            lon: [-pi, pi],
            lat: [-pi / 2.0, pi / 2.0],
            width: (360.0 * DEFAULT_PIXELS_PER_DEGREE) as u32,
            height: (180.0 * DEFAULT_PIXELS_PER_DEGREE) as u32,
        }
    }
}

/// One camera's map onto an output surface: its fisheye (col, row) per output pixel
/// ([`NO_SOURCE`] where it does not see the point) and the blend weight (0 there).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraMap {
    /// Source (col, row) per output pixel.
    pub lut: RemapLut,
    /// Blend weight per output pixel, row-major.
    pub weight: Vec<f32>,
}

/// How [`Engine::render_rig`](crate::Engine::render_rig) maps and samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigOptions {
    /// world2cam: the toolbox's invpol or the exact inverse.
    pub projection: Projection,
    /// Interpolation (the border does not matter: weights are 0 outside the images) and the
    /// fill value of output pixels no camera sees.
    pub sample: SampleOptions,
}

/// A rendered rig output.
#[derive(Debug, Clone, PartialEq)]
pub struct RigRender {
    /// The blended image (the cameras' pixel format).
    pub image: ImageBuf,
    /// Σ wᵢ per output pixel: 0 where no camera sees the point.
    pub weight_sum: Vec<f32>,
}

impl RigRender {
    /// Whether output pixel (col x, row y) is seen by at least one camera.
    pub fn covered(&self, x: u32, y: u32) -> bool {
        self.weight_sum[(y * self.image.width + x) as usize] > 0.0
    }

    /// The coverage mask (`omniwarp rig --mask-out`): a Gray8 image of the output's size, 255
    /// where at least one camera sees the pixel, else 0.
    pub fn mask(&self) -> Result<ImageBuf> {
        let data = self
            .weight_sum
            .iter()
            .map(|&s| if s > 0.0 { 255 } else { 0 })
            .collect();
        let (w, h) = (self.image.width, self.image.height);
        ImageBuf::from_bytes(w, h, crate::image::PixelFormat::Gray8, data)
    }
}

/// Blends the cameras' images warped onto the surface (`warped[i]` sampled through `maps[i]`)
/// with their weights: Σ wᵢ sᵢ / Σ wᵢ where Σ wᵢ > 0, else `fill`; integer formats rounded
/// half up.
pub fn blend(warped: &[ImageBuf], maps: &[CameraMap], fill: [f64; 4]) -> Result<RigRender> {
    let first = warped
        .first()
        .ok_or_else(|| Error::param("rig images", "no cameras to blend"))?;
    let (w, h, format) = (first.width, first.height, first.format);
    if maps.len() != warped.len() {
        return Err(Error::param(
            "rig maps",
            format!("{} maps for {} images", maps.len(), warped.len()),
        ));
    }
    for (img, map) in warped.iter().zip(maps) {
        if (img.width, img.height, img.format) != (w, h, format)
            || (map.lut.width, map.lut.height) != (w, h)
            || map.weight.len() != w as usize * h as usize
        {
            return Err(Error::param(
                "rig blend",
                "warped images and maps differ in size or format",
            ));
        }
    }
    let mut image = ImageBuf::new(w, h, format)?;
    let mut weight_sum = vec![0f32; w as usize * h as usize];
    let channels = format.channels();
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let mut acc = [0f64; 4];
            let mut sum = 0f64;
            for (img, map) in warped.iter().zip(maps) {
                let wt = f64::from(map.weight[i]);
                if wt > 0.0 {
                    sum += wt;
                    for (c, a) in acc.iter_mut().enumerate().take(channels as usize) {
                        *a += wt * img.get(x, y, c as u32);
                    }
                }
            }
            weight_sum[i] = sum as f32;
            for (c, a) in acc.iter().enumerate().take(channels as usize) {
                let v = if sum > 0.0 { a / sum } else { fill[c] };
                image.set(x, y, c as u32, quantize(format, v));
            }
        }
    }
    Ok(RigRender { image, weight_sum })
}

/// The f64 map of one camera onto a surface (the CPU engines' core): per output pixel the
/// source (col, row) and weight, or `None`.
pub(crate) fn map_row(
    camera: &RigCamera,
    proj: &Projector<'_>,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
    row: u32,
    out: &mut [([f32; 2], f32)],
) {
    for (x, o) in out.iter_mut().enumerate() {
        let p = surface.point(f64::from(row), x as f64);
        *o = match camera.source(proj, p, projection, blend) {
            Some((px, w)) => ([px.x as f32, px.y as f32], w as f32),
            None => ([NO_SOURCE; 2], 0.0),
        };
    }
}

#[cfg(test)]
mod render_tests {
    use super::*;

    #[test]
    fn the_mask_is_the_coverage() -> Result<()> {
        let r = RigRender {
            image: ImageBuf::new(3, 2, crate::image::PixelFormat::Rgb8)?,
            weight_sum: vec![0.0, 0.5, 0.0, 1e-9, 0.0, 2.0],
        };
        let m = r.mask()?;
        assert_eq!(
            (m.width, m.height, m.format),
            (3, 2, crate::image::PixelFormat::Gray8)
        );
        assert_eq!(m.data, [0, 255, 0, 255, 0, 255]);
        for (i, &v) in m.data.iter().enumerate() {
            assert_eq!(r.covered(i as u32 % 3, i as u32 / 3), v == 255);
        }
        Ok(())
    }
}
