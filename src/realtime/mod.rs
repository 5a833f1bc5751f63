//! Real-time remapping: a frame loop that undistorts a stream of frames whose extrinsics
//! change every frame (a virtual pan/tilt camera, a vehicle's pose), and pose paths that say
//! where the virtual camera looks at each frame time.

pub mod frame_loop;
/// Pose paths (moved to [`crate::view::path`]).
pub use crate::view::path;

pub use frame_loop::{Extrinsics, FrameLoop, FrameLoopConfig, FrameOutput, LoopMode, MAX_DEPTH};
pub use path::{frame_time, Keyframe, PosePath};
