//! The user's changes to a rig file's output surface (command-line flags, JSON, query
//! strings): each field left out keeps the rig file's (or the default) value.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{Birdseye, Rig, Surround, SurroundProjection};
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
