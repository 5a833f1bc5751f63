//! The frame loop: one object that owns the resources of a fixed camera, view kind, output
//! size and input format, and per frame takes new extrinsics and undistorts a frame.
//!
//! On the GPU everything is created in [`FrameLoop::new`]: the pipelines, and per in-flight
//! frame (the loop's `depth`, 1 to [`MAX_DEPTH`]) a mapped upload buffer (frame + view
//! uniform), the source, view-uniform, output and MAP_READ staging buffers (and the LUT in
//! [`LoopMode::Lut`]) with their bind groups. A frame is one command submission: copy the
//! upload in, [compute the LUT,] sample, copy the output to staging; frame N + 1 is submitted
//! before frame N is read back, so uploads, compute and readback of consecutive frames overlap.
//! [`GpuContext::stats`](crate::gpu::GpuContext::stats) shows that no pipeline, buffer or bind
//! group is created after `new`. The frame loop does not tile: the frame, the output and the LUT
//! must each fit one storage binding ([`GpuContext::binding_limit`](crate::gpu::GpuContext::binding_limit)),
//! else `new` returns an error (the one-shot [`crate::Engine::undistort`] tiles).
//!
//! On the native engine a frame is computed when submitted, into a reused output (hand
//! outputs back with [`FrameLoop::recycle`]) and, in LUT mode, a reused table; on the f64 reference
//! it is the one-shot LUT then remap. The GPU half lives in `crate::gpu::frame`.
//!
//! ```
//! use omniwarp::realtime::{Extrinsics, FrameLoop, FrameLoopConfig};
//! use omniwarp::{Engine, ImageBuf, PixelFormat, View, SO3};
//! let model = omniwarp::assets::sample_camera().scaled(0.1, 160, 160)?; // 160 x 160 frames
//! let view = View::perspective_sf(4.0, 64, 48)?;
//! let config = FrameLoopConfig::new(&model, &view, PixelFormat::Gray8);
//! let mut frames = FrameLoop::new(&Engine::Native, &config)?;
//! let frame = ImageBuf::new(160, 160, PixelFormat::Gray8)?;
//! for k in 0..3 {
//!     let pose = Extrinsics::Camera(SO3::exp(glam::DVec3::new(0.0, 0.0, 0.1 * k as f64)));
//!     if let Some(out) = frames.submit(&frame, pose)? {
//!         assert_eq!((out.image.width, out.image.height), (64, 48));
//!     }
//! }
//! while let Some(out) = frames.next_output()? {
//!     frames.recycle(out.image);
//! }
//! # Ok::<(), omniwarp::Error>(())
//! ```

// Without the `gpu` feature the loop has only its CPU engine: its matches are irrefutable.
#![cfg_attr(not(feature = "gpu"), allow(irrefutable_let_patterns, unused_mut))]

use std::collections::VecDeque;

use crate::camera::Camera;
use crate::engine::contract::check_image;
use crate::engine::Engine;
use crate::error::{Error, GpuErrorKind, Result};
#[cfg(feature = "gpu")]
use crate::gpu::frame::{FrameSetup, GpuFrames};
use crate::image::{Border, ImageBuf, PixelFormat, SampleOptions};
use crate::lie::CameraPose;
use crate::lie::{SE3, SO3};
use crate::view::{Projection, View};

/// The most frames a loop keeps in flight.
pub const MAX_DEPTH: usize = 3;

/// How each frame is mapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoopMode {
    /// The fused kernel: the mapping computed per output pixel while sampling, no LUT.
    #[default]
    Fused,
    /// Regenerate the LUT, then remap through it (on the GPU in the same submission; the LUT
    /// never leaves the device).
    Lut,
}

crate::names::spelled_enum!(LoopMode, "frame loop mode", {
    Fused => "fused",
    Lut => "lut",
});

/// The extrinsics of one frame: where the virtual camera looks.
///
/// Views are direction-only (every output pixel is a ray from the fisheye's centre), so only
/// rotations matter: the translation of a pose is ignored (a virtual camera moved away from
/// the fisheye's centre would need the scene's depth).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Extrinsics {
    /// The virtual camera's orientation relative to the fisheye camera: the rotation taking
    /// the virtual frame to the fisheye frame (both OCamCalib axes), as [`View::rotation`].
    Camera(SO3),
    /// The virtual camera's pose relative to the fisheye camera: the virtual -> fisheye
    /// motion (OCamCalib axes), as [`PosePath::pose_at`](crate::realtime::PosePath::pose_at)
    /// gives it; its rotation is used.
    CameraSe3(SE3),
    /// The virtual camera's pose in the vehicle frame: its vehicle -> virtual-camera motion
    /// (P_C = R P_V + t, camera in OCamCalib axes), with the fisheye's own pose
    /// [`FrameLoopConfig::camera_pose`]. The rotation used is R_fisheye · R_virtualᵀ.
    Vehicle(CameraPose),
}

impl From<SO3> for Extrinsics {
    fn from(r: SO3) -> Self {
        Extrinsics::Camera(r)
    }
}

impl From<SE3> for Extrinsics {
    fn from(p: SE3) -> Self {
        Extrinsics::CameraSe3(p)
    }
}

impl From<CameraPose> for Extrinsics {
    fn from(p: CameraPose) -> Self {
        Extrinsics::Vehicle(p)
    }
}

/// What a frame loop is built for.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameLoopConfig {
    /// The fisheye camera.
    pub model: Camera,
    /// The output view template: kind, intrinsics, size (its rotation is replaced per frame).
    pub view: View,
    /// How rays become fisheye pixels.
    pub projection: Projection,
    /// Interpolation, border, fill.
    pub sample: SampleOptions,
    /// Width of the input frames.
    pub input_width: u32,
    /// Height of the input frames.
    pub input_height: u32,
    /// Pixel format of the input (and output) frames.
    pub format: PixelFormat,
    /// Fused kernel or LUT + remap.
    pub mode: LoopMode,
    /// Frames in flight on the GPU, 1 ..= [`MAX_DEPTH`] (2: double buffering).
    pub depth: usize,
    /// The fisheye camera's pose in the vehicle frame, for [`Extrinsics::Vehicle`].
    pub camera_pose: CameraPose,
}

impl FrameLoopConfig {
    /// A loop for `view` over frames of `model`'s size in `format`: invpol projection,
    /// default sampling, fused mode, depth 2, the fisheye at the vehicle's origin.
    pub fn new(model: &Camera, view: &View, format: PixelFormat) -> Self {
        FrameLoopConfig {
            model: model.clone(),
            view: view.clone(),
            projection: Projection::default(),
            sample: SampleOptions::default(),
            input_width: model.width(),
            input_height: model.height(),
            format,
            mode: LoopMode::default(),
            depth: 2,
            camera_pose: CameraPose::default(),
        }
    }

    /// The rotation (virtual -> fisheye) of `pose`.
    pub fn rotation(&self, pose: &Extrinsics) -> SO3 {
        match pose {
            Extrinsics::Camera(r) => *r,
            Extrinsics::CameraSe3(p) => p.rotation,
            Extrinsics::Vehicle(v) => {
                self.camera_pose.vehicle_to_camera.rotation * v.vehicle_to_camera.rotation.inverse()
            }
        }
    }

    /// The view of one frame: the template turned by `pose`.
    pub fn view_for(&self, pose: &Extrinsics) -> View {
        self.view.clone().rotated(self.rotation(pose))
    }
}

/// One undistorted frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameOutput {
    /// The frame's number: 0 for the first frame submitted to the loop, then 1, 2, ...
    pub index: u64,
    /// The output image (the view's size, the input's format).
    pub image: ImageBuf,
}

/// The per-frame work of a frame loop (see the module docs). It owns a clone of its
/// [`Engine`] (cheap: the GPU context is shared).
pub struct FrameLoop {
    config: FrameLoopConfig,
    engine: LoopEngine,
    /// Outputs handed back for reuse.
    free: Vec<ImageBuf>,
    /// Index of the next frame submitted.
    next_index: u64,
}

impl std::fmt::Debug for FrameLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameLoop")
            .field("config", &self.config)
            .field("next_index", &self.next_index)
            .finish_non_exhaustive()
    }
}

enum LoopEngine {
    #[cfg(feature = "gpu")]
    Gpu(Box<GpuFrames>),
    /// Native or f64 CPU: frames computed at submit, waiting here to be taken.
    Cpu {
        /// The engine (native or reference).
        engine: Engine,
        done: VecDeque<FrameOutput>,
        table: Vec<[f32; 2]>,
    },
}

impl FrameLoop {
    /// Builds the loop on (a clone of) `engine`: checks the configuration and, on the GPU,
    /// compiles the pipelines and creates every buffer and bind group the frames use.
    pub fn new(engine: &Engine, config: &FrameLoopConfig) -> Result<Self> {
        // The camera is not validated again: a `Camera` is valid by construction.
        config.view.validate()?;
        config.sample.validate(config.format)?;
        crate::image::check_size("frame size", config.input_width, config.input_height)?;
        if !(1..=MAX_DEPTH).contains(&config.depth) {
            return Err(Error::param(
                "frame loop depth",
                format!("{} (must be 1 to {MAX_DEPTH})", config.depth),
            ));
        }
        let engine = match engine {
            #[cfg(feature = "gpu")]
            Engine::Gpu(ctx) => {
                let setup = FrameSetup {
                    model: &config.model,
                    view: &config.view,
                    projection: config.projection,
                    sample: config.sample,
                    input_width: config.input_width,
                    input_height: config.input_height,
                    format: config.format,
                    lut_mode: config.mode == LoopMode::Lut,
                    depth: config.depth,
                };
                LoopEngine::Gpu(Box::new(GpuFrames::new(ctx.clone(), &setup)?))
            }
            Engine::Native | Engine::Reference => LoopEngine::Cpu {
                engine: engine.clone(),
                done: VecDeque::new(),
                table: Vec::new(),
            },
        };
        Ok(FrameLoop {
            config: config.clone(),
            engine,
            free: Vec::new(),
            next_index: 0,
        })
    }

    /// The configuration the loop was built for.
    pub fn config(&self) -> &FrameLoopConfig {
        &self.config
    }

    /// Frames submitted and not yet returned.
    pub fn in_flight(&self) -> usize {
        match &self.engine {
            #[cfg(feature = "gpu")]
            LoopEngine::Gpu(g) => g.order.len(),
            LoopEngine::Cpu { done, .. } => done.len(),
        }
    }

    /// Hands an output image back for reuse by a later frame (it must be an output of this
    /// loop; anything else is dropped).
    pub fn recycle(&mut self, image: ImageBuf) {
        let v = &self.config.view;
        let ok =
            (image.width, image.height, image.format) == (v.width, v.height, self.config.format);
        if ok && self.free.len() < MAX_DEPTH + 1 {
            self.free.push(image);
        }
    }

    fn output_image(&mut self) -> Result<ImageBuf> {
        match self.free.pop() {
            Some(img) => Ok(img),
            None => ImageBuf::new(
                self.config.view.width,
                self.config.view.height,
                self.config.format,
            ),
        }
    }

    fn check_frame(&self, frame: &ImageBuf) -> Result<()> {
        let c = &self.config;
        if (frame.width, frame.height, frame.format) != (c.input_width, c.input_height, c.format) {
            return Err(Error::param(
                "frame",
                format!(
                    "frame {}: {}x{} {:?}, but the loop was built for {}x{} {:?}",
                    self.next_index,
                    frame.width,
                    frame.height,
                    frame.format,
                    c.input_width,
                    c.input_height,
                    c.format
                ),
            ));
        }
        check_image("frame", frame.into())
    }

    /// Submits `frame` with its extrinsics. When the loop already holds `depth` frames, the
    /// oldest is finished first and returned (on the GPU, after the new frame's upload is
    /// queued behind the frames in flight).
    pub fn submit(
        &mut self,
        frame: &ImageBuf,
        pose: impl Into<Extrinsics>,
    ) -> Result<Option<FrameOutput>> {
        self.check_frame(frame)?;
        let view = self.config.view_for(&pose.into());
        let index = self.next_index;
        let depth = self.config.depth;
        let ready = if self.in_flight() >= depth {
            self.next_output()?
        } else {
            None
        };
        match &mut self.engine {
            #[cfg(feature = "gpu")]
            LoopEngine::Gpu(g) => g.submit(frame, &view, index)?,
            LoopEngine::Cpu { engine, .. } => {
                let native = matches!(engine, Engine::Native);
                let image = self.compute_cpu(native, frame, &view)?;
                if let LoopEngine::Cpu { done, .. } = &mut self.engine {
                    done.push_back(FrameOutput { index, image });
                }
            }
        }
        self.next_index += 1;
        Ok(ready)
    }

    fn compute_cpu(&mut self, native: bool, frame: &ImageBuf, view: &View) -> Result<ImageBuf> {
        let c = &self.config;
        if !native {
            return Engine::Reference.undistort(&c.model, view, c.projection, frame, &c.sample);
        }
        let (model, projection, sample, mode) = (c.model.clone(), c.projection, c.sample, c.mode);
        let mut out = self.output_image()?;
        if sample.border == Border::Transparent {
            out.data.fill(0);
        }
        match mode {
            LoopMode::Fused => crate::native::undistort_into(
                &model,
                view,
                projection,
                frame.into(),
                &sample,
                &mut out,
            ),
            LoopMode::Lut => {
                if let LoopEngine::Cpu { table, .. } = &mut self.engine {
                    crate::native::lut_into(&model, view, projection, table)?;
                    crate::native::remap_into(frame.into(), table, &sample, &mut out);
                }
            }
        }
        Ok(out)
    }

    /// Waits for the oldest frame in flight and returns it; `None` when none is in flight.
    pub fn next_output(&mut self) -> Result<Option<FrameOutput>> {
        if let LoopEngine::Cpu { done, .. } = &mut self.engine {
            return Ok(done.pop_front());
        }
        if self.in_flight() == 0 {
            return Ok(None);
        }
        let mut image = self.output_image()?;
        let index = match &mut self.engine {
            #[cfg(feature = "gpu")]
            LoopEngine::Gpu(g) => g.finish_oldest(&mut image)?,
            LoopEngine::Cpu { .. } => None,
        };
        Ok(index.map(|index| FrameOutput { index, image }))
    }

    /// Undistorts one frame and waits for it (no overlap with other frames): `submit`, then
    /// every output up to this one. Frames still in flight before the call are dropped.
    pub fn process(&mut self, frame: &ImageBuf, pose: impl Into<Extrinsics>) -> Result<ImageBuf> {
        let index = self.next_index;
        self.submit(frame, pose)?;
        loop {
            match self.next_output()? {
                Some(out) if out.index == index => return Ok(out.image),
                Some(out) => self.recycle(out.image),
                None => {
                    return Err(Error::gpu(
                        GpuErrorKind::Internal,
                        "frame loop",
                        format!("frame {index} was lost"),
                    ))
                }
            }
        }
    }
}
