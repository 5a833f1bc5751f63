//! Real-time remapping: a frame loop that undistorts a stream of frames whose extrinsics
//! change every frame (a virtual pan/tilt camera, a vehicle's pose), and pose paths that say
//! where the virtual camera looks at each frame time.

pub mod frame_loop;
pub mod pipe;
/// Pose paths (moved to [`crate::view::path`]).
pub use crate::view::path;

pub use frame_loop::{Extrinsics, FrameLoop, FrameLoopConfig, FrameOutput, LoopMode, MAX_DEPTH};
pub use path::{frame_time, Keyframe, PosePath};
pub use pipe::{InputError, PipeError, Piped};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::image::Size;

/// The calibration for frames of `size` (`omniwarp stream --size`): `model` itself for its own
/// size or none given, else `model` scaled to a size of the same aspect ratio. Any other size
/// is an [`Error::Spec`] naming `--size`.
///
/// ```
/// use omniwarp::image::Size;
/// let cam = omniwarp::assets::sample_camera(); // 1600 x 1600
/// let half = omniwarp::realtime::camera_for_frames(cam.clone(), Some(Size { width: 800, height: 800 }))?;
/// assert_eq!((half.width(), half.height()), (800, 800));
/// assert!(omniwarp::realtime::camera_for_frames(cam, Some(Size { width: 800, height: 600 })).is_err());
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn camera_for_frames(model: Camera, size: Option<Size>) -> Result<Camera> {
    let Some(s) = size else { return Ok(model) };
    if (s.width, s.height) == (model.width(), model.height()) {
        return Ok(model);
    }
    if u64::from(s.width) * u64::from(model.height())
        != u64::from(s.height) * u64::from(model.width())
    {
        return Err(Error::Spec(format!(
            "--size {}x{}: the calibration is for {}x{} frames (give that size, or one of the \
             same aspect ratio)",
            s.width,
            s.height,
            model.width(),
            model.height()
        )));
    }
    let scale = f64::from(s.width) / f64::from(model.width());
    model.scaled(scale, s.width, s.height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_of_the_calibration_aspect_scale_it() -> Result<()> {
        let cam = crate::assets::sample_camera();
        let size = |width, height| Some(Size { width, height });
        assert_eq!(camera_for_frames(cam.clone(), None)?, cam);
        assert_eq!(camera_for_frames(cam.clone(), size(1600, 1600))?, cam);
        let half = camera_for_frames(cam.clone(), size(400, 400))?;
        assert_eq!(half, cam.scaled(0.25, 400, 400)?);
        match camera_for_frames(cam, size(400, 300)) {
            Err(Error::Spec(msg)) => assert_eq!(
                msg,
                "--size 400x300: the calibration is for 1600x1600 frames (give that size, or \
                 one of the same aspect ratio)"
            ),
            other => panic!("{other:?}"),
        }
        Ok(())
    }
}
