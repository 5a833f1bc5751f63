//! Pose paths: the virtual camera's orientation (or SE3 pose) as a function of time, from
//! timestamped keyframes interpolated on the Lie group (SO3 geodesic, SE3 geodesic), or a
//! constant pan rate.
//!
//! Values are in the [`View::rotation`](crate::view::View::rotation) convention: the motion
//! taking the virtual camera's frame to the fisheye camera's frame, both in OCamCalib axes.
//! The CSV columns are in the CLI's forward-left-up convention (`--yaw/--pitch/--roll`,
//! `--rotvec`) and are converted on reading; interpolation commutes with that fixed change of
//! axes, so it makes no difference which axes it runs in.
//!
//! ## CSV format
//! The first line that is neither blank nor a `#` comment is a header naming the columns, in
//! this order (spaces around commas are allowed):
//! - `t,yaw,pitch,roll`: seconds, then degrees (R = Rz(yaw) Ry(pitch) Rx(roll), yaw > 0 turns
//!   left, pitch > 0 looks down, roll > 0 rolls right);
//! - `t,rx,ry,rz`: seconds, then a rotation vector in radians (forward-left-up axes);
//! - `t,rx,ry,rz,tx,ty,tz`: an SE3 pose: the rotation vector and the virtual camera's centre
//!   (forward-left-up axes, any length unit) relative to the fisheye camera.
//!
//! Every later line is one keyframe; times strictly increase. Outside the keyframes' time
//! range the path holds the first or last keyframe.
//!
//! ```
//! use omniwarp::realtime::PosePath;
//! let csv = "t,yaw,pitch,roll\n0,30,0,0\n2,-30,10,0\n";
//! let path = omniwarp::io::pose_csv::parse_str(csv, "pan.csv")?;
//! let start = omniwarp::view::rotation_from_ypr(30f64.to_radians(), 0.0, 0.0);
//! assert!(path.rotation_at(0.0).angle_to(&start) < 1e-12);
//! assert!(path.rotation_at(-5.0).angle_to(&start) < 1e-12); // clamped
//! # Ok::<(), omniwarp::Error>(())
//! ```

use glam::DVec3;

use super::rotation_from_ypr;
use crate::error::{Error, Result};
use crate::lie::{SE3, SO3};

/// One keyframe: a time (seconds) and the value there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keyframe<T> {
    /// Seconds.
    pub t: f64,
    /// The orientation or pose at `t`.
    pub value: T,
}

/// What a path is made of.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// Orientation keyframes, SO3 geodesic between them.
    Rotations(Vec<Keyframe<SO3>>),
    /// SE3 keyframes, SE3 geodesic (exp / log) between them.
    Poses(Vec<Keyframe<SE3>>),
    /// Yaw = rate * t (radians per second), forward-left-up, no pitch or roll.
    PanRate(f64),
}

/// The virtual camera's orientation or pose over time (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct PosePath {
    kind: Kind,
}

fn check_times<T>(keys: &[Keyframe<T>]) -> std::result::Result<(), String> {
    if keys.is_empty() {
        return Err("no keyframes".into());
    }
    for (k, key) in keys.iter().enumerate() {
        if !key.t.is_finite() {
            return Err(format!("keyframe {k}: time {} is not finite", key.t));
        }
        if k > 0 && key.t <= keys[k - 1].t {
            return Err(format!(
                "keyframe {k}: time {} s is not after the previous keyframe's {} s (times must \
                 strictly increase)",
                key.t,
                keys[k - 1].t
            ));
        }
    }
    Ok(())
}

/// The segment of `keys` (sorted, non-empty) holding `t` and the fraction along it, or the
/// keyframe itself when `t` is on one or outside the range.
enum At<'a, T> {
    Key(&'a T),
    Between(&'a T, &'a T, f64),
}

fn locate<T>(keys: &[Keyframe<T>], t: f64) -> At<'_, T> {
    let first = &keys[0];
    let last = &keys[keys.len() - 1];
    // NaN holds the first keyframe.
    if t.is_nan() || t <= first.t {
        return At::Key(&first.value);
    }
    if t >= last.t {
        return At::Key(&last.value);
    }
    // The first keyframe after t: 1 ..= len - 1 here.
    let i = keys.partition_point(|k| k.t <= t);
    let (a, b) = (&keys[i - 1], &keys[i]);
    if t == a.t {
        return At::Key(&a.value);
    }
    At::Between(&a.value, &b.value, (t - a.t) / (b.t - a.t))
}

impl PosePath {
    /// A path through orientation keyframes (seconds, [`View::rotation`]s); times must
    /// strictly increase.
    ///
    /// [`View::rotation`]: crate::view::View::rotation
    pub fn from_rotations(keys: Vec<Keyframe<SO3>>) -> Result<Self> {
        check_times(&keys).map_err(|m| Error::param("pose path", m))?;
        Ok(PosePath {
            kind: Kind::Rotations(keys),
        })
    }

    /// A path through SE3 keyframes (seconds, virtual -> fisheye motions in OCamCalib axes);
    /// times must strictly increase.
    pub fn from_poses(keys: Vec<Keyframe<SE3>>) -> Result<Self> {
        check_times(&keys).map_err(|m| Error::param("pose path", m))?;
        Ok(PosePath {
            kind: Kind::Poses(keys),
        })
    }

    /// A constant pan: yaw = `deg_per_s` * t (degrees; > 0 turns left), no pitch or roll.
    pub fn pan_rate(deg_per_s: f64) -> Result<Self> {
        if !deg_per_s.is_finite() {
            return Err(Error::param(
                "pan rate",
                format!("{deg_per_s} °/s (must be finite)"),
            ));
        }
        Ok(PosePath {
            kind: Kind::PanRate(deg_per_s.to_radians()),
        })
    }

    /// One orientation for all time.
    pub fn constant(rotation: SO3) -> Self {
        PosePath {
            kind: Kind::Rotations(vec![Keyframe {
                t: 0.0,
                value: rotation,
            }]),
        }
    }

    /// The pose at `t` seconds (virtual -> fisheye motion; zero translation for orientation
    /// paths). Keyframes are returned exactly at their own times.
    pub fn pose_at(&self, t: f64) -> SE3 {
        match &self.kind {
            Kind::Poses(keys) => match locate(keys, t) {
                At::Key(k) => *k,
                At::Between(a, b, s) => a.interpolate(b, s),
            },
            _ => SE3::new(self.rotation_at(t), DVec3::ZERO),
        }
    }

    /// The orientation at `t` seconds (a [`View::rotation`](crate::view::View::rotation)).
    pub fn rotation_at(&self, t: f64) -> SO3 {
        match &self.kind {
            Kind::Rotations(keys) => match locate(keys, t) {
                At::Key(k) => *k,
                At::Between(a, b, s) => a.interpolate(b, s),
            },
            Kind::Poses(_) => self.pose_at(t).rotation,
            Kind::PanRate(rate) => rotation_from_ypr(rate * t, 0.0, 0.0),
        }
    }

    /// The keyframes' time range (seconds); `None` for a pan rate.
    pub fn time_range(&self) -> Option<(f64, f64)> {
        let ends = |a: f64, b: f64| Some((a, b));
        match &self.kind {
            Kind::Rotations(k) => ends(k[0].t, k[k.len() - 1].t),
            Kind::Poses(k) => ends(k[0].t, k[k.len() - 1].t),
            Kind::PanRate(_) => None,
        }
    }

    /// The number of keyframes (0 for a pan rate).
    pub fn keyframe_count(&self) -> usize {
        match &self.kind {
            Kind::Rotations(k) => k.len(),
            Kind::Poses(k) => k.len(),
            Kind::PanRate(_) => 0,
        }
    }
}

/// The time (seconds) of frame `index` (0-based) at `fps` frames per second.
pub fn frame_time(index: u64, fps: f64) -> f64 {
    index as f64 / fps
}
