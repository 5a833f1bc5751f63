//! The banded driver shared by every kernel built on `shaders/common/sample.wgsl` (remap,
//! fused undistortion).
//!
//! The driver tiles the output in bands of rows so that every storage binding fits
//! [`GpuContext::binding_limit`] (and 2 GiB): the output tile (rows padded to whole u32 words),
//! the source row window the band reads, and the kernel's own per-row data (bindings 3 and up).

use std::ops::Deref;

use crate::error::{Error, GpuErrorKind, Result};
use crate::gpu::context::PooledBuffer;
use crate::gpu::readback::read_buffer;
use crate::gpu::shaders::KernelSource;
use crate::gpu::uniforms::{border_code, format_code, interp_code, SampleParams};
use crate::gpu::GpuContext;
use crate::image::{Border, ImageBuf, ImageRef, PixelFormat, SampleOptions};

/// Workgroup edge of sampling kernels: their `main` is `@workgroup_size(16, 16)`.
pub(crate) const WORKGROUP: u32 = 16;

/// The largest binding a sampling kernel uses, whatever the device allows: its byte offsets
/// and word indices are u32 (and row arithmetic i32) in the WGSL.
pub(crate) const MAX_SAMPLER_BINDING: u64 = 1 << 31;

/// Extra source rows taken on each side of a band's window (the footprint is exact for a
/// LUT; the margin absorbs any disagreement between a row computed on the CPU and the GPU).
pub(crate) const WINDOW_MARGIN: i64 = 1;

/// Output pixels per invocation and the u32 words they fill (`group_pixels` / `group_words`
/// in sample.wgsl).
pub(crate) const fn group_shape(f: PixelFormat) -> (u32, u32) {
    match f {
        PixelFormat::Gray8 => (4, 1),
        PixelFormat::Rgb8 => (4, 3),
        PixelFormat::Gray16 => (2, 1),
        PixelFormat::Rgba16 => (1, 2),
        PixelFormat::Rgba8 | PixelFormat::GrayF32 => (1, 1),
    }
}

/// A buffer a kernel binds from binding 3 on: owned, or borrowed from the context's pool.
pub(crate) enum ExtraBuffer<'c> {
    /// A buffer the kernel created (e.g. a uniform).
    Owned(wgpu::Buffer),
    /// A pooled buffer (returned to the pool when dropped).
    Pooled(PooledBuffer<'c>),
}

impl Deref for ExtraBuffer<'_> {
    type Target = wgpu::Buffer;
    fn deref(&self) -> &wgpu::Buffer {
        match self {
            ExtraBuffer::Owned(b) => b,
            ExtraBuffer::Pooled(b) => b,
        }
    }
}

impl From<wgpu::Buffer> for ExtraBuffer<'_> {
    fn from(b: wgpu::Buffer) -> Self {
        ExtraBuffer::Owned(b)
    }
}

impl<'c> From<PooledBuffer<'c>> for ExtraBuffer<'c> {
    fn from(b: PooledBuffer<'c>) -> Self {
        ExtraBuffer::Pooled(b)
    }
}

/// One band of output rows and the source rows it reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Band {
    /// First output row.
    pub row0: u32,
    /// Output rows.
    pub rows: u32,
    /// Source rows `[s0, s0 + n)` uploaded for it; `None` when it reads none.
    pub src: Option<(u32, u32)>,
}

/// Bytes rounded up to whole u32 words.
pub(crate) const fn align4(n: u64) -> u64 {
    n.div_ceil(4) * 4
}

/// Splits `out_height` output rows into bands whose output tile (`dst_row_bytes` per row),
/// per-row kernel data (`extra_bytes_per_row`) and source window (`src_stride` bytes per row
/// of the window `source_rows(row0, rows)` asks for) each fit `limit` bytes. Bands are as tall
/// as the first two allow, halved while the window does not fit.
pub(crate) fn plan_bands(
    out_height: u32,
    dst_row_bytes: u64,
    extra_bytes_per_row: u64,
    src_stride: u64,
    src_height: u32,
    limit: u64,
    source_rows: &dyn Fn(u32, u32) -> Option<(u32, u32)>,
) -> Result<Vec<Band>> {
    let per_row = dst_row_bytes.max(extra_bytes_per_row);
    let max_rows = (limit / per_row.max(1)).min(u64::from(out_height)) as u32;
    if max_rows == 0 {
        return Err(Error::gpu(
            GpuErrorKind::BindingLimit,
            "sampler",
            format!(
                "one output row needs {per_row} bytes in one binding, more than the binding limit \
             of {limit} bytes"
            ),
        ));
    }
    let window = |row0, rows| {
        source_rows(row0, rows).and_then(|(s0, n)| {
            let n = n.min(src_height.saturating_sub(s0));
            (n > 0).then_some((s0, n))
        })
    };
    let mut bands = Vec::new();
    let (mut row0, mut try_rows) = (0, max_rows);
    while row0 < out_height {
        let mut rows = try_rows.min(out_height - row0);
        loop {
            let src = window(row0, rows);
            let bytes = src.map_or(0, |(_, n)| align4(u64::from(n) * src_stride));
            if bytes <= limit {
                bands.push(Band { row0, rows, src });
                break;
            }
            if rows == 1 {
                let (s0, n) = src.unwrap_or_default();
                return Err(Error::gpu(
                    GpuErrorKind::BindingLimit,
                    "sampler",
                    format!(
                        "output row {row0} reads source rows {s0}..{} ({bytes} bytes), more than \
                     the binding limit of {limit} bytes: the source window does not fit even \
                     for a one-row tile",
                        s0 + n
                    ),
                ));
            }
            rows /= 2;
        }
        row0 += rows;
        // Grow back after a band had to shrink, without rescanning the largest size each time.
        try_rows = rows.saturating_mul(2).min(max_rows);
    }
    Ok(bands)
}

/// One sampling-kernel run for [`run_sampler`].
pub(crate) struct SamplerJob<'a, 'c> {
    /// The kernel: sample.wgsl + a file declaring `sp`, `src`, `dst`, `source_coord`, `main`.
    pub kernel: &'a KernelSource,
    /// The source image.
    pub src: ImageRef<'a>,
    /// Output width.
    pub out_width: u32,
    /// Output height.
    pub out_height: u32,
    /// Interpolation, border, fill.
    pub opts: &'a SampleOptions,
    /// The output's initial contents (kept where Transparent samples nothing); zeros if `None`.
    pub dst: Option<&'a ImageBuf>,
    /// `(dst_row0, dst_rows)` -> the source rows `(s0, n)` that band reads (border-mapped, with
    /// a margin), `None` when it reads none. Rows outside the window read the fill value.
    pub source_rows: &'a dyn Fn(u32, u32) -> Option<(u32, u32)>,
    /// Bytes of the kernel's largest per-output-row binding (bindings 3 and up).
    pub extra_bytes_per_row: u64,
    /// `(dst_row0, dst_rows)` -> the buffers of bindings 3, 4, ... for that band.
    pub extra: &'a dyn Fn(u32, u32) -> Result<Vec<ExtraBuffer<'c>>>,
}

impl SamplerJob<'_, '_> {
    /// The bands [`run_sampler`] splits this job into on `ctx`.
    pub(crate) fn bands(&self, ctx: &GpuContext) -> Result<Vec<Band>> {
        let (group_px, group_words) = group_shape(self.src.format);
        let dst_row_bytes = u64::from(self.out_width.div_ceil(group_px) * group_words) * 4;
        plan_bands(
            self.out_height,
            dst_row_bytes,
            self.extra_bytes_per_row,
            self.src.stride() as u64,
            self.src.height,
            ctx.binding_limit().min(MAX_SAMPLER_BINDING),
            self.source_rows,
        )
    }
}

/// Runs a kernel built on sample.wgsl over the whole output, band by band (see
/// [`plan_bands`]): per band it uploads the [`SampleParams`], the source row window (bytes of
/// whole rows, tightly packed), the output tile (rows padded to whole u32 words; the `dst`
/// contents under Transparent, else left to the kernel, which writes every word) and the
/// kernel's extra buffers, dispatches 16 x 16 workgroups over (pixel groups, rows), and reads
/// the tile back, stripping the padding. Returns the output image (source format).
pub(crate) fn run_sampler<'c>(ctx: &'c GpuContext, job: &SamplerJob<'_, 'c>) -> Result<ImageBuf> {
    let src = job.src;
    let format = src.format;
    let (group_px, group_words) = group_shape(format);
    let groups_per_row = job.out_width.div_ceil(group_px);
    let row_words = groups_per_row * group_words;
    let dst_row_bytes = u64::from(row_words) * 4;
    let out_stride = job.out_width as usize * format.pixel_bytes() as usize;
    let src_stride = src.stride() as u64;
    let bands = job.bands(ctx)?;
    // Format, interpolation and border are WGSL override constants: each combination is its
    // own pipeline, so the driver's compiler removes every branch the job does not take.
    let constants = [
        ("FORMAT", f64::from(format_code(format))),
        ("INTERP", f64::from(interp_code(job.opts.interp))),
        ("BORDER", f64::from(border_code(job.opts.border))),
    ];
    let pipeline = ctx.pipeline(job.kernel.name, &job.kernel.source(), &constants)?;
    let transparent = job.opts.border == Border::Transparent;
    let mut out = ImageBuf::new(job.out_width, job.out_height, format)?;
    let fill = job.opts.fill.map(|v| v as f32);
    for band in bands {
        let (s0, n) = band.src.unwrap_or((0, 0));
        let params = SampleParams {
            fill,
            src_width: src.width,
            src_height: src.height,
            src_row0: s0,
            src_rows: n,
            src_stride: src_stride as u32,
            dst_width: job.out_width,
            dst_rows: band.rows,
            dst_row0: band.row0,
            dst_row_words: row_words,
            format: format_code(format),
            interp: interp_code(job.opts.interp),
            border: border_code(job.opts.border),
        };
        let pbuf = ctx.uniform("sample params", &params);
        // The source window: whole rows, one contiguous byte range of the image.
        let window = &src.data[s0 as usize * src.stride()..(s0 + n) as usize * src.stride()];
        let sbuf = ctx.buffer(
            "sample source",
            align4(window.len() as u64).max(4),
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        );
        write_padded(ctx, &sbuf, window);
        let tile_bytes = u64::from(band.rows) * dst_row_bytes;
        let dbuf = ctx.buffer(
            "sample output",
            tile_bytes,
            wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
        );
        let mut enc = ctx.encoder();
        if transparent {
            match job.dst {
                Some(d) => {
                    let mut tile = vec![0u8; tile_bytes as usize];
                    for (r, row) in tile.chunks_exact_mut(dst_row_bytes as usize).enumerate() {
                        let start = (band.row0 as usize + r) * out_stride;
                        row[..out_stride].copy_from_slice(&d.data[start..start + out_stride]);
                    }
                    ctx.queue.write_buffer(&dbuf, 0, &tile);
                }
                None => enc.clear_buffer(&dbuf, 0, None),
            }
        }
        let extra = (job.extra)(band.row0, band.rows)?;
        let mut bindings: Vec<&wgpu::Buffer> = vec![&pbuf, &sbuf, &dbuf];
        bindings.extend(extra.iter().map(|b| &**b));
        let bind = ctx.bind_group(&pipeline, &bindings);
        let groups = (
            groups_per_row.div_ceil(WORKGROUP),
            band.rows.div_ceil(WORKGROUP),
        );
        ctx.dispatch(&mut enc, &pipeline, &bind, groups);
        ctx.submit_compute(enc)?;
        let tile: Vec<u8> = read_buffer(ctx, &dbuf, tile_bytes)?;
        for (r, row) in tile.chunks_exact(dst_row_bytes as usize).enumerate() {
            let start = (band.row0 as usize + r) * out_stride;
            out.data[start..start + out_stride].copy_from_slice(&row[..out_stride]);
        }
    }
    ctx.check(job.kernel.name)?;
    Ok(out)
}

/// Writes `bytes` to the start of `buf` (whose size is `bytes` rounded up to whole words),
/// zero-padding the last word.
pub(crate) fn write_padded(ctx: &GpuContext, buf: &wgpu::Buffer, bytes: &[u8]) {
    let whole = bytes.len() / 4 * 4;
    if whole > 0 {
        ctx.queue.write_buffer(buf, 0, &bytes[..whole]);
    }
    if whole < bytes.len() {
        let mut tail = [0u8; 4];
        tail[..bytes.len() - whole].copy_from_slice(&bytes[whole..]);
        ctx.queue.write_buffer(buf, whole as u64, &tail);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_shapes_fill_whole_words() {
        for f in PixelFormat::ALL {
            let (p, w) = group_shape(f);
            assert_eq!(p * f.pixel_bytes(), 4 * w, "{f:?}");
        }
    }

    #[test]
    fn bands_fit_the_limit_and_cover_the_output() -> Result<()> {
        // 100 output rows of 400 bytes, per-row extra 800 bytes, source window = the band's
        // rows +- 3 of a 120-row source with a 1000-byte stride; limit 10 000 bytes.
        let rows_of = |y0: u32, n: u32| Some((y0.saturating_sub(3), n + 6));
        let bands = plan_bands(100, 400, 800, 1000, 120, 10_000, &rows_of)?;
        let mut next = 0;
        for b in &bands {
            assert_eq!(b.row0, next);
            assert!(u64::from(b.rows) * 800 <= 10_000);
            let (_, n) = b.src.unwrap();
            assert!(u64::from(n) * 1000 <= 10_000, "{b:?}");
            next += b.rows;
        }
        assert_eq!(next, 100);
        // Extra data allows 12 rows; a window of rows + 6 fits for at most 4 rows: 12 -> 6 -> 3.
        assert!(bands.iter().all(|b| b.rows <= 4), "{bands:?}");
        Ok(())
    }

    #[test]
    fn a_window_too_big_for_one_row_is_an_error() {
        let whole = |_: u32, _: u32| Some((0, 120));
        let e = plan_bands(100, 400, 800, 1000, 120, 10_000, &whole).unwrap_err();
        assert!(e.to_string().contains("source window"), "{e}");
        let wide = plan_bands(100, 20_000, 0, 1000, 120, 10_000, &|_, _| None).unwrap_err();
        assert!(wide.to_string().contains("one output row"), "{wide}");
    }
}
