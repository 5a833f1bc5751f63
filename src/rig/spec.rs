//! The user's changes to a rig file's output surface (command-line flags, JSON, query
//! strings): each field left out keeps the rig file's (or the default) value.

use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{Birdseye, Rig, Surround, SurroundProjection};
use crate::camera::Projection;
use crate::error::{Error, Result};

/// Changes to the rig's bird's-eye view.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BirdseyeSpec {
    /// Forward extent [min, max] (metres).
    pub x: Option<[f64; 2]>,
    /// Lateral extent [min, max] (metres, left > 0).
    pub y: Option<[f64; 2]>,
    /// The ground plane's height in the vehicle frame (metres).
    pub z: Option<f64>,
    /// Output size (width, height); not with `ppm`.
    pub size: Option<(u32, u32)>,
    /// Pixels per metre; not with `size`. Neither: the rig's pixel size over the new extent.
    pub ppm: Option<f64>,
}

impl BirdseyeSpec {
    /// The bird's-eye view: the rig file's (or its default) with these changes.
    pub fn resolve(&self, rig: &Rig) -> Result<Birdseye> {
        let base = match rig.birdseye {
            Some(b) => b,
            None => rig.default_birdseye()?,
        };
        let (x, y, z) = (
            self.x.unwrap_or(base.x),
            self.y.unwrap_or(base.y),
            self.z.unwrap_or(base.z),
        );
        match (self.size, self.ppm) {
            (Some(_), Some(_)) => Err(Error::InvalidParameter {
                what: "bird's-eye size",
                msg: "give a size or pixels per metre, not both".into(),
            }),
            (Some((w, h)), None) => Birdseye::new(z, x, y, w, h),
            (None, Some(ppm)) => Birdseye::with_resolution(z, x, y, ppm),
            // Keep the file's pixel size over a new extent.
            (None, None) => {
                let ppm = f64::from(base.height) / (base.x[1] - base.x[0]);
                Birdseye::with_resolution(z, x, y, ppm)
            }
        }
    }
}

/// Changes to the rig's surround panorama.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurroundSpec {
    /// Sphere or cylinder.
    pub projection: Option<SurroundProjection>,
    /// The surface's radius (metres).
    pub radius: Option<f64>,
    /// Its centre [x, y, z] in the vehicle frame (metres).
    pub centre: Option<[f64; 3]>,
    /// Azimuth range [min, max] (degrees, 0 = forward, > 0 right).
    pub lon_deg: Option<[f64; 2]>,
    /// Elevation range [min, max] (degrees).
    pub lat_deg: Option<[f64; 2]>,
    /// Output size (width, height).
    pub size: Option<(u32, u32)>,
}

impl SurroundSpec {
    /// The panorama: the rig file's (or its default) with these changes, validated.
    pub fn resolve(&self, rig: &Rig) -> Result<Surround> {
        let mut s = rig.surround.unwrap_or_else(|| rig.default_surround());
        if let Some(p) = self.projection {
            s.projection = p;
        }
        if let Some(r) = self.radius {
            s.radius = r;
        }
        if let Some(c) = self.centre {
            s.centre = DVec3::from_array(c);
        }
        if let Some(l) = self.lon_deg {
            s.lon = l.map(f64::to_radians);
        }
        if let Some(l) = self.lat_deg {
            s.lat = l.map(f64::to_radians);
        }
        if let Some((w, h)) = self.size {
            (s.width, s.height) = (w, h);
        }
        s.validate()?;
        Ok(s)
    }
}

/// Which output of a rig to render.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SurfaceKind {
    /// The ground plane seen from above.
    Birdseye,
    /// A 360° panorama around a point of the vehicle.
    Surround,
}

crate::names::spelled_enum!(SurfaceKind, "rig output", {
    Birdseye => "birdseye",
    Surround => "surround",
});

impl Rig {
    /// The output rendered when none is asked for: the bird's-eye view, or the surround
    /// panorama when the file has only a `[surround]`.
    pub fn default_surface(&self) -> SurfaceKind {
        if self.birdseye.is_none() && self.surround.is_some() {
            SurfaceKind::Surround
        } else {
            SurfaceKind::Birdseye
        }
    }

    /// Checks that `count` images were given, one per camera; else an [`Error::Spec`]
    /// naming the rig `file` and its cameras in order.
    pub fn check_image_count(&self, count: usize, file: &Path) -> Result<()> {
        if count == self.cameras.len() {
            return Ok(());
        }
        let names: Vec<_> = self.cameras.iter().map(|c| c.name.as_str()).collect();
        Err(Error::Spec(format!(
            "{count} images for the {} cameras of {} ({}): give one per camera, in this order",
            self.cameras.len(),
            file.display(),
            names.join(", ")
        )))
    }

    /// The projection method `method` asks for on the rig: invpol by default (which the
    /// OCamCalib cameras use; every other model projects exactly whatever the method);
    /// `invpol` asked for is an [`Error::Spec`] when a camera has another model
    /// ([`Camera::projection_for`](crate::Camera::projection_for) names it).
    pub fn projection_for(&self, method: Option<Projection>) -> Result<Projection> {
        let other = self.cameras.iter().find(|c| c.model.ocam().is_none());
        match (method, other) {
            (Some(Projection::Invpol), Some(c)) => c
                .model
                .projection_for(method, &format!("rig camera `{}`", c.name)),
            (method, _) => Ok(method.unwrap_or(Projection::Invpol)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::RigCamera;

    #[test]
    fn image_count_and_method_are_checked_against_the_cameras() -> Result<()> {
        let cam = |name: &str, model| RigCamera::new(name, model, Default::default());
        let sample = crate::assets::sample_camera();
        let kb4 = crate::workloads::camera(crate::ModelKind::Kb4, 64, 48)?;
        let mut rig = Rig {
            cameras: vec![cam("front", sample)?, cam("left", kb4)?],
            birdseye: None,
            surround: None,
            blend: Default::default(),
        };
        assert_eq!(rig.default_surface(), SurfaceKind::Birdseye);
        rig.check_image_count(rig.cameras.len(), Path::new("rig.toml"))?;
        match rig.check_image_count(1, Path::new("rig.toml")) {
            Err(Error::Spec(msg)) => assert!(
                msg.starts_with(&format!(
                    "1 images for the {} cameras of rig.toml (",
                    rig.cameras.len()
                )),
                "{msg}"
            ),
            other => panic!("{other:?}"),
        }
        assert_eq!(rig.projection_for(None)?, Projection::Invpol);
        assert_eq!(
            rig.projection_for(Some(Projection::Exact))?,
            Projection::Exact
        );
        match rig.projection_for(Some(Projection::Invpol)) {
            Err(Error::Spec(msg)) => assert!(
                msg.starts_with("--method invpol: rig camera `left` is a kb4 camera"),
                "{msg}"
            ),
            other => panic!("{other:?}"),
        }
        rig.cameras.pop();
        assert_eq!(
            rig.projection_for(Some(Projection::Invpol))?,
            Projection::Invpol
        );
        rig.surround = Some(rig.default_surround());
        assert_eq!(rig.default_surface(), SurfaceKind::Surround);
        Ok(())
    }
}
