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
//! On the native backend a frame is computed when submitted, into a reused output (hand
//! outputs back with [`FrameLoop::recycle`]) and, in LUT mode, a reused table; on the f64 CPU
//! twin it is the one-shot LUT then remap.
//!
//! ```
//! use omniwarp::realtime::{Extrinsics, FrameLoop, FrameLoopConfig};
//! use omniwarp::{Engine, ImageBuf, PixelFormat, View, SO3};
//! let model = omniwarp::assets::sample_model().scaled(0.1, 160, 160)?; // 160 x 160 frames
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

use std::collections::VecDeque;
use std::sync::mpsc::{channel, Receiver};

use crate::backend::Backend;
use crate::camera::OcamModel;
use crate::cpu::sample::check_image;
use crate::error::{Error, Result};
use crate::gpu::remap::{
    align4, border_code, format_code, group_shape, interp_code, MAX_SAMPLER_BINDING, WORKGROUP,
};
use crate::gpu::uniforms::{OcamParams, SampleParams, ViewParams};
use crate::gpu::{shaders, GpuContext};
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
    pub model: OcamModel,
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
    pub fn new(model: &OcamModel, view: &View, format: PixelFormat) -> Self {
        FrameLoopConfig {
            model: model.clone(),
            view: *view,
            projection: Projection::default(),
            sample: SampleOptions::default(),
            input_width: model.width,
            input_height: model.height,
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
        self.view.rotated(self.rotation(pose))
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

/// The per-frame work of a frame loop (see the module docs).
pub struct FrameLoop<'a> {
    config: FrameLoopConfig,
    engine: LoopEngine<'a>,
    /// Outputs handed back for reuse.
    free: Vec<ImageBuf>,
    /// Index of the next frame submitted.
    next_index: u64,
}

impl std::fmt::Debug for FrameLoop<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameLoop")
            .field("config", &self.config)
            .field("next_index", &self.next_index)
            .finish_non_exhaustive()
    }
}

enum LoopEngine<'a> {
    Gpu(Box<GpuEngine<'a>>),
    /// Native or f64 CPU: frames computed at submit, waiting here to be taken.
    Cpu {
        native: bool,
        done: VecDeque<FrameOutput>,
        table: Vec<[f32; 2]>,
    },
}

impl<'a> FrameLoop<'a> {
    /// Builds the loop on `backend`: checks the configuration and, on the GPU, compiles the
    /// pipelines and creates every buffer and bind group the frames use.
    pub fn new(engine: &'a crate::Engine, config: &FrameLoopConfig) -> Result<Self> {
        let backend = engine.backend();
        config.model.validate()?;
        config.view.validate()?;
        config.sample.validate(config.format)?;
        crate::image::check_size("frame size", config.input_width, config.input_height)?;
        if !(1..=MAX_DEPTH).contains(&config.depth) {
            return Err(Error::param(
                "frame loop depth",
                format!("{} (must be 1 to {MAX_DEPTH})", config.depth),
            ));
        }
        let engine = match backend {
            Backend::Gpu(ctx) => LoopEngine::Gpu(Box::new(GpuEngine::new(ctx, config)?)),
            Backend::Native | Backend::Cpu => LoopEngine::Cpu {
                native: matches!(backend, Backend::Native),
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
        check_image("frame", frame)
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
            LoopEngine::Gpu(g) => g.submit(frame, &view, index)?,
            LoopEngine::Cpu { native, .. } => {
                let native = *native;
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
            let lut = crate::cpu::lut(&c.model, view, c.projection)?;
            return crate::cpu::remap(frame, &lut, &c.sample, None);
        }
        let (model, projection, sample, mode) = (c.model.clone(), c.projection, c.sample, c.mode);
        let mut out = self.output_image()?;
        if sample.border == Border::Transparent {
            out.data.fill(0);
        }
        match mode {
            LoopMode::Fused => {
                crate::native::undistort_into(&model, view, projection, frame, &sample, &mut out)
            }
            LoopMode::Lut => {
                if let LoopEngine::Cpu { table, .. } = &mut self.engine {
                    crate::native::lut_into(&model, view, projection, table);
                    crate::native::remap_into(frame, table, &sample, &mut out);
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
                None => return Err(Error::Gpu(format!("frame {index} was lost"))),
            }
        }
    }
}

/// The GPU buffers and bind groups of one in-flight frame.
struct Slot {
    /// MAP_WRITE | COPY_SRC: the frame (padded to whole words), then the view uniform at
    /// `view_offset`. Mapped while the slot is free.
    upload: wgpu::Buffer,
    src: wgpu::Buffer,
    view: wgpu::Buffer,
    dst: wgpu::Buffer,
    staging: wgpu::Buffer,
    /// The LUT pass's bind group (LUT mode).
    lut_bind: Option<wgpu::BindGroup>,
    sample_bind: wgpu::BindGroup,
    /// Set when `upload` was asked to map: the callback's result arrives here.
    upload_mapping: Option<MapResult>,
    /// The frame in flight: its index, submission and staging mapping.
    pending: Option<Pending>,
}

struct Pending {
    index: u64,
    submission: wgpu::SubmissionIndex,
    mapped: MapResult,
}

struct GpuEngine<'a> {
    ctx: &'a GpuContext,
    projection: Projection,
    slots: Vec<Slot>,
    /// Slots in flight, oldest first.
    order: VecDeque<usize>,
    next_slot: usize,
    lut_pipeline: Option<std::sync::Arc<wgpu::ComputePipeline>>,
    sample_pipeline: std::sync::Arc<wgpu::ComputePipeline>,
    src_len: usize,
    src_bytes: u64,
    view_offset: u64,
    dst_row_bytes: usize,
    out_stride: usize,
    tile_bytes: u64,
    groups_per_row: u32,
    out_size: (u32, u32),
    transparent: bool,
}

/// Offset alignment of the view uniform inside the upload buffer.
const UPLOAD_ALIGN: u64 = 256;

fn map_error(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Gpu(format!("frame loop: {what}: {e}"))
}

impl<'a> GpuEngine<'a> {
    fn new(ctx: &'a GpuContext, c: &FrameLoopConfig) -> Result<Self> {
        use wgpu::BufferUsages as U;
        let (w, h) = (c.view.width, c.view.height);
        let format = c.format;
        let (group_px, group_words) = group_shape(format);
        let groups_per_row = w.div_ceil(group_px);
        let dst_row_bytes = u64::from(groups_per_row * group_words) * 4;
        let tile_bytes = dst_row_bytes * u64::from(h);
        let src_stride = u64::from(c.input_width) * u64::from(format.pixel_bytes());
        let src_len = (src_stride * u64::from(c.input_height)) as usize;
        let src_bytes = align4(src_len as u64).max(4);
        let lut_bytes = u64::from(w) * u64::from(h) * 8;
        let limit = ctx.binding_limit().min(MAX_SAMPLER_BINDING);
        let fits = |what: &str, bytes: u64| {
            if bytes > limit {
                Err(Error::Gpu(format!(
                    "frame loop: the {what} ({bytes} bytes) exceeds the storage binding limit of \
                     {limit} bytes; the frame loop does not tile (the one-shot undistortion does, \
                     or use the native backend)"
                )))
            } else {
                Ok(())
            }
        };
        fits("input frame", src_bytes)?;
        fits("output frame", tile_bytes)?;
        if c.mode == LoopMode::Lut {
            fits("LUT", lut_bytes)?;
        }
        let kernel = match c.mode {
            LoopMode::Fused => &shaders::UNDISTORT,
            LoopMode::Lut => &shaders::REMAP,
        };
        let constants = [
            ("FORMAT", f64::from(format_code(format))),
            ("INTERP", f64::from(interp_code(c.sample.interp))),
            ("BORDER", f64::from(border_code(c.sample.border))),
        ];
        let sample_pipeline = ctx.pipeline(kernel.name, &kernel.source(), &constants)?;
        let lut_pipeline = match c.mode {
            LoopMode::Lut => Some(ctx.pipeline(shaders::LUT.name, &shaders::LUT.source(), &[])?),
            LoopMode::Fused => None,
        };
        let params = SampleParams {
            fill: c.sample.fill.map(|v| v as f32),
            src_width: c.input_width,
            src_height: c.input_height,
            src_row0: 0,
            src_rows: c.input_height,
            src_stride: src_stride as u32,
            dst_width: w,
            dst_rows: h,
            dst_row0: 0,
            dst_row_words: groups_per_row * group_words,
            format: format_code(format),
            interp: interp_code(c.sample.interp),
            border: border_code(c.sample.border),
        };
        let sp = ctx.uniform("frame loop sample params", &params);
        let cam = ctx.uniform("frame loop ocam", &OcamParams::new(&c.model));
        let view_offset = src_bytes.div_ceil(UPLOAD_ALIGN) * UPLOAD_ALIGN;
        let view_size = std::mem::size_of::<ViewParams>() as u64;
        let mut slots = Vec::with_capacity(c.depth);
        for _ in 0..c.depth {
            let upload = ctx.create_buffer(
                "frame loop upload",
                view_offset + view_size,
                U::MAP_WRITE | U::COPY_SRC,
            );
            let src = ctx.create_buffer("frame loop source", src_bytes, U::STORAGE | U::COPY_DST);
            let view = ctx.create_buffer("frame loop view", view_size, U::UNIFORM | U::COPY_DST);
            let dst = ctx.create_buffer(
                "frame loop output",
                tile_bytes,
                U::STORAGE | U::COPY_SRC | U::COPY_DST,
            );
            let staging =
                ctx.create_buffer("frame loop readback", tile_bytes, U::MAP_READ | U::COPY_DST);
            let (lut_bind, sample_bind) = match &lut_pipeline {
                Some(lp) => {
                    let lut = ctx.create_buffer("frame loop lut", lut_bytes, U::STORAGE);
                    let lb = ctx.bind_group(lp, &[&cam, &view, &lut]);
                    let sb = ctx.bind_group(&sample_pipeline, &[&sp, &src, &dst, &lut]);
                    (Some(lb), sb)
                }
                None => (
                    None,
                    ctx.bind_group(&sample_pipeline, &[&sp, &src, &dst, &cam, &view]),
                ),
            };
            let mut slot = Slot {
                upload,
                src,
                view,
                dst,
                staging,
                lut_bind,
                sample_bind,
                upload_mapping: None,
                pending: None,
            };
            slot.upload_mapping = Some(request_map(&slot.upload, wgpu::MapMode::Write));
            slots.push(slot);
        }
        ctx.check("frame loop setup")?;
        Ok(GpuEngine {
            ctx,
            projection: c.projection,
            slots,
            order: VecDeque::new(),
            next_slot: 0,
            lut_pipeline,
            sample_pipeline,
            src_len,
            src_bytes,
            view_offset,
            dst_row_bytes: dst_row_bytes as usize,
            out_stride: w as usize * format.pixel_bytes() as usize,
            tile_bytes,
            groups_per_row,
            out_size: (w, h),
            transparent: c.sample.border == Border::Transparent,
        })
    }

    /// Uploads and submits one frame into the next free slot (the caller made room).
    fn submit(&mut self, frame: &ImageBuf, view: &View, index: u64) -> Result<()> {
        let k = self.next_slot;
        let ctx = self.ctx;
        let slot = &mut self.slots[k];
        if slot.pending.is_some() {
            return Err(Error::Gpu("frame loop: no free slot (a bug)".into()));
        }
        // The upload buffer was asked to map when the slot was last read back (or created).
        if let Some(rx) = slot.upload_mapping.take() {
            wait_mapping(ctx, &rx, "mapping the upload buffer")?;
        }
        let params = ViewParams::new(view, self.projection, 0, self.out_size.1);
        {
            let mut range = slot
                .upload
                .get_mapped_range_mut(..)
                .map_err(|e| map_error("upload", e))?;
            range.slice(..self.src_len).copy_from_slice(&frame.data);
            let pad = self.src_bytes as usize - self.src_len;
            range
                .slice(self.src_len..self.src_len + pad)
                .copy_from_slice(&[0u8; 4][..pad]);
            let vo = self.view_offset as usize;
            range
                .slice(vo..vo + std::mem::size_of::<ViewParams>())
                .copy_from_slice(bytemuck::bytes_of(&params));
        }
        slot.upload.unmap();
        let mut enc = ctx.encoder();
        enc.copy_buffer_to_buffer(&slot.upload, 0, &slot.src, 0, self.src_bytes);
        enc.copy_buffer_to_buffer(
            &slot.upload,
            self.view_offset,
            &slot.view,
            0,
            std::mem::size_of::<ViewParams>() as u64,
        );
        if self.transparent {
            enc.clear_buffer(&slot.dst, 0, None);
        }
        let (w, h) = self.out_size;
        if let (Some(lp), Some(lb)) = (&self.lut_pipeline, &slot.lut_bind) {
            ctx.dispatch(
                &mut enc,
                lp,
                lb,
                (w.div_ceil(WORKGROUP), h.div_ceil(WORKGROUP)),
            );
        }
        let groups = (
            self.groups_per_row.div_ceil(WORKGROUP),
            h.div_ceil(WORKGROUP),
        );
        ctx.dispatch(&mut enc, &self.sample_pipeline, &slot.sample_bind, groups);
        enc.copy_buffer_to_buffer(&slot.dst, 0, &slot.staging, 0, self.tile_bytes);
        let submission = ctx.queue.submit([enc.finish()]);
        slot.pending = Some(Pending {
            index,
            submission,
            mapped: request_map(&slot.staging, wgpu::MapMode::Read),
        });
        self.order.push_back(k);
        self.next_slot = (k + 1) % self.slots.len();
        Ok(())
    }

    /// Waits for the oldest frame in flight and copies it into `out`; its index, or `None`.
    fn finish_oldest(&mut self, out: &mut ImageBuf) -> Result<Option<u64>> {
        let Some(k) = self.order.pop_front() else {
            return Ok(None);
        };
        let ctx = self.ctx;
        let slot = &mut self.slots[k];
        let Some(p) = slot.pending.take() else {
            return Err(Error::Gpu(
                "frame loop: a slot in flight has no frame (a bug)".into(),
            ));
        };
        ctx.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(p.submission),
                timeout: None,
            })
            .map_err(|e| map_error("waiting for the device", e))?;
        wait_mapping(ctx, &p.mapped, "reading the output back")?;
        {
            let range = slot
                .staging
                .get_mapped_range(..)
                .map_err(|e| map_error("readback", e))?;
            if self.dst_row_bytes == self.out_stride {
                let n = out.data.len();
                out.data.copy_from_slice(&range[..n]);
            } else {
                for (o, row) in out
                    .data
                    .chunks_exact_mut(self.out_stride)
                    .zip(range.chunks_exact(self.dst_row_bytes))
                {
                    o.copy_from_slice(&row[..self.out_stride]);
                }
            }
        }
        slot.staging.unmap();
        slot.upload_mapping = Some(request_map(&slot.upload, wgpu::MapMode::Write));
        ctx.check("frame loop")?;
        Ok(Some(p.index))
    }
}

/// The result of a map request, delivered by its callback.
type MapResult = Receiver<std::result::Result<(), wgpu::BufferAsyncError>>;

/// Asks `buffer` to map; the callback's result arrives on the returned receiver.
fn request_map(buffer: &wgpu::Buffer, mode: wgpu::MapMode) -> MapResult {
    let (tx, rx) = channel();
    buffer.map_async(mode, .., move |res| {
        let _ = tx.send(res);
    });
    rx
}

/// Non-blocking polls before [`wait_mapping`] falls back to waiting for all submitted work.
const MAP_SPINS: u32 = 1000;

/// Polls the device until the mapping behind `rx` is done (its buffer's work is complete, so
/// this does not wait for later submissions).
fn wait_mapping(ctx: &GpuContext, rx: &MapResult, what: &str) -> Result<()> {
    for spin in 0..=MAP_SPINS {
        match rx.try_recv() {
            Ok(r) => return r.map_err(|e| map_error(what, e)),
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                return Err(map_error(what, "the map callback was dropped"))
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {
                let poll = if spin < MAP_SPINS {
                    wgpu::PollType::Poll
                } else {
                    wgpu::PollType::wait_indefinitely()
                };
                ctx.device.poll(poll).map_err(|e| map_error(what, e))?;
            }
        }
    }
    match rx.try_recv() {
        Ok(r) => r.map_err(|e| map_error(what, e)),
        Err(_) => Err(map_error(what, "the buffer never mapped")),
    }
}
