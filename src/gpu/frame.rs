//! The frame loop's GPU engine ([`crate::realtime::FrameLoop`] on a GPU): per in-flight frame
//! a mapped upload buffer (frame + view uniform), the source, view-uniform, output and
//! MAP_READ staging buffers (and the LUT in LUT mode) with their bind groups, all made once. A
//! frame is one command submission: copy the upload in, [compute the LUT,] sample, copy the
//! output to staging; frame N + 1 is submitted before frame N is read back. Readback goes
//! through [`crate::gpu::readback`]'s map requests.

use std::collections::VecDeque;
use std::sync::Arc;

use crate::camera::Camera;
use crate::error::{Error, GpuErrorKind, Result};
use crate::gpu::readback::{request_map, wait_mapping, MapResult};
use crate::gpu::sampler::{align4, group_shape, MAX_SAMPLER_BINDING, WORKGROUP};
use crate::gpu::uniforms::{
    border_code, format_code, interp_code, AreaParams, CameraParams, SampleParams, ViewParams,
};
use crate::gpu::{shaders, GpuContext};
use crate::image::{Border, ImageBuf, Interp, PixelFormat, SampleOptions};
use crate::view::{Projection, View};

/// The operation errors name.
const OP: &str = "frame loop";

/// What a GPU frame loop is built for (a checked configuration).
pub(crate) struct FrameSetup<'a> {
    /// The fisheye camera.
    pub model: &'a Camera,
    /// The output view template (its size; the rotation comes per frame).
    pub view: &'a View,
    /// How rays become fisheye pixels.
    pub projection: Projection,
    /// Interpolation, border, fill.
    pub sample: SampleOptions,
    /// Input frame size.
    pub input_width: u32,
    /// Input frame height.
    pub input_height: u32,
    /// Input and output format.
    pub format: PixelFormat,
    /// LUT + remap (else the fused kernel).
    pub lut_mode: bool,
    /// Frames in flight.
    pub depth: usize,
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

/// The GPU half of a frame loop: every pipeline, buffer and bind group, made once.
pub(crate) struct GpuFrames {
    ctx: Arc<GpuContext>,
    projection: Projection,
    slots: Vec<Slot>,
    /// Slots in flight, oldest first.
    pub(crate) order: VecDeque<usize>,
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
    Error::gpu(GpuErrorKind::Map, OP, format!("frame loop: {what}: {e}"))
}

impl GpuFrames {
    /// Compiles the pipelines and creates every buffer and bind group of `c` on `ctx`.
    pub(crate) fn new(ctx: Arc<GpuContext>, c: &FrameSetup<'_>) -> Result<Self> {
        use wgpu::BufferUsages as U;
        // The area filter's footprint needs the neighbours' mapping: it always runs as the LUT
        // pass, then the area kernel over the whole LUT.
        let area = c.sample.interp == Interp::Area;
        let (w, h) = (c.view.width, c.view.height);
        let lut_mode = c.lut_mode || area;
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
                Err(Error::gpu(
                    GpuErrorKind::BindingLimit,
                    OP,
                    format!(
                    "frame loop: the {what} ({bytes} bytes) exceeds the storage binding limit of \
                     {limit} bytes; the frame loop does not tile (the one-shot undistortion does, \
                     or use the native backend)"
                ),
                ))
            } else {
                Ok(())
            }
        };
        fits("input frame", src_bytes)?;
        fits("output frame", tile_bytes)?;
        if lut_mode {
            fits("LUT", lut_bytes)?;
        }
        let kernel = if area {
            &shaders::REMAP_AREA
        } else if lut_mode {
            &shaders::REMAP
        } else {
            &shaders::UNDISTORT
        };
        // The area kernel's point sample is bilinear's.
        let interp = if area {
            Interp::Bilinear
        } else {
            c.sample.interp
        };
        let constants = [
            ("FORMAT", f64::from(format_code(format))),
            ("INTERP", f64::from(interp_code(interp))),
            ("BORDER", f64::from(border_code(c.sample.border))),
        ];
        let sample_pipeline = ctx.pipeline(kernel.name, &kernel.source(), &constants)?;
        let lut_pipeline = match lut_mode {
            true => Some(ctx.pipeline(shaders::LUT.name, &shaders::LUT.source(), &[])?),
            false => None,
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
            interp: interp_code(interp),
            border: border_code(c.sample.border),
        };
        let sp = ctx.uniform("frame loop sample params", &params);
        let area_params = ctx.uniform(
            "frame loop area params",
            &AreaParams {
                lut_row0: 0,
                lut_height: h,
                max_footprint: c.sample.max_footprint as f32,
                blend: crate::footprint::BLEND as f32,
            },
        );
        let cam = ctx.uniform("frame loop ocam", &CameraParams::new(c.model));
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
                    let sb = if area {
                        ctx.bind_group(&sample_pipeline, &[&sp, &src, &dst, &lut, &area_params])
                    } else {
                        ctx.bind_group(&sample_pipeline, &[&sp, &src, &dst, &lut])
                    };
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
        Ok(GpuFrames {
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
    pub(crate) fn submit(&mut self, frame: &ImageBuf, view: &View, index: u64) -> Result<()> {
        let k = self.next_slot;
        let ctx = &*self.ctx;
        let slot = &mut self.slots[k];
        if slot.pending.is_some() {
            return Err(Error::gpu(
                GpuErrorKind::Internal,
                OP,
                "frame loop: no free slot (a bug)",
            ));
        }
        // The upload buffer was asked to map when the slot was last read back (or created).
        if let Some(rx) = slot.upload_mapping.take() {
            wait_mapping(ctx, &rx, OP, "mapping the upload buffer")?;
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
    pub(crate) fn finish_oldest(&mut self, out: &mut ImageBuf) -> Result<Option<u64>> {
        let Some(k) = self.order.pop_front() else {
            return Ok(None);
        };
        let ctx = &*self.ctx;
        let slot = &mut self.slots[k];
        let Some(p) = slot.pending.take() else {
            return Err(Error::gpu(
                GpuErrorKind::Internal,
                OP,
                "frame loop: a slot in flight has no frame (a bug)",
            ));
        };
        ctx.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(p.submission),
                timeout: None,
            })
            .map_err(|e| {
                Error::gpu(
                    GpuErrorKind::Wait,
                    OP,
                    format!("frame loop: waiting for the device: {e}"),
                )
            })?;
        wait_mapping(ctx, &p.mapped, OP, "reading the output back")?;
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
