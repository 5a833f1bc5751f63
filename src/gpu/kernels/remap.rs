//! Driver of `shaders/remap.wgsl`: a LUT sampled through the banded driver
//! ([`crate::gpu::sampler`]). The twin is the f64 reference's remap.

use crate::error::Result;
use crate::gpu::sampler::{run_sampler, ExtraBuffer, SamplerJob, WINDOW_MARGIN};
use crate::gpu::shaders;
use crate::gpu::uniforms::AreaParams;
use crate::gpu::GpuContext;
use crate::image::{Border, ImageBuf, ImageRef, Interp, RemapLut, SampleOptions};
use crate::sampling::{border_range, footprint, is_no_source, COORD_LIMIT};

/// The source rows that LUT rows `[y0, y0 + rows)` read under `opts` for a `src_height`-row
/// source (border-mapped, plus [`WINDOW_MARGIN`]); entries with no source, and Transparent
/// entries outside the source, read none.
pub(crate) fn lut_source_rows(
    lut: &RemapLut,
    src_width: u32,
    src_height: u32,
    opts: &SampleOptions,
    y0: u32,
    rows: u32,
) -> Option<(u32, u32)> {
    let w = lut.width as usize;
    let entries = lut
        .map
        .get(y0 as usize * w..(y0 + rows) as usize * w)
        .unwrap_or_default();
    let (max_col, max_row) = (f64::from(src_width - 1), f64::from(src_height - 1));
    let h = i64::from(src_height);
    let pad = if opts.interp == Interp::Area {
        crate::footprint::max_reach(opts.max_footprint).ceil() as i64
    } else {
        0
    };
    let (mut lo, mut hi) = (i64::MAX, i64::MIN);
    for &[c, r] in entries {
        let (c, r) = (f64::from(c), f64::from(r));
        if is_no_source(c, r) {
            continue;
        }
        let (c, r) = (
            c.clamp(-COORD_LIMIT, COORD_LIMIT),
            r.clamp(-COORD_LIMIT, COORD_LIMIT),
        );
        if opts.border == Border::Transparent
            && !((0.0..=max_col).contains(&c) && (0.0..=max_row).contains(&r))
        {
            continue;
        }
        let (a, b) = footprint(r, opts.interp);
        let m = WINDOW_MARGIN + pad;
        if let Some((a, b)) = border_range(a - m, b + m, h, opts.border) {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    (lo <= hi).then(|| (lo as u32, (hi - lo + 1) as u32))
}

/// Remaps checked `src` through a checked `lut` on the GPU: output pixel (col x, row y)
/// samples the source at `lut.at(x, y)` = (col, row), pixel centres at integers, with `opts`'
/// interpolation and border; the output has the LUT's size and the source's format, starting
/// from `dst` (or zeros) where [`Border::Transparent`] samples nothing. Same contract as the
/// f64 reference (to within f32 rounding: 1 level for integer formats). Large images are
/// tiled to fit [`GpuContext::binding_limit`]; `Err` when one output row's source rows alone
/// do not fit.
pub(crate) fn remap(
    ctx: &GpuContext,
    src: ImageRef<'_>,
    lut: &RemapLut,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
) -> Result<ImageBuf> {
    with_remap_job(ctx, src, lut, opts, dst, |job| run_sampler(ctx, job))
}

/// The number of output tiles (row bands) [`remap`] uses for these inputs on `ctx`.
pub(crate) fn remap_tile_count(
    ctx: &GpuContext,
    src: ImageRef<'_>,
    lut: &RemapLut,
    opts: &SampleOptions,
) -> Result<usize> {
    with_remap_job(ctx, src, lut, opts, None, |job| Ok(job.bands(ctx)?.len()))
}

/// Builds the remap's [`SamplerJob`] and hands it to `f`.
fn with_remap_job<'c, R>(
    ctx: &'c GpuContext,
    src: ImageRef<'_>,
    lut: &RemapLut,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
    f: impl FnOnce(&SamplerJob<'_, 'c>) -> Result<R>,
) -> Result<R> {
    let w = lut.width as usize;
    let entry_bytes = std::mem::size_of::<[f32; 2]>();
    let area = opts.interp == Interp::Area;
    let source_rows = |y0, rows| lut_source_rows(lut, src.width, src.height, opts, y0, rows);
    let extra = |y0: u32, rows: u32| -> Result<Vec<ExtraBuffer<'c>>> {
        // Area reads the neighbours' entries: one LUT row of halo on each side.
        let (r0, r1) = if area {
            (y0.saturating_sub(1), (y0 + rows + 1).min(lut.height))
        } else {
            (y0, y0 + rows)
        };
        let part = &lut.map[r0 as usize * w..r1 as usize * w];
        let buf = ctx.buffer(
            "remap lut",
            std::mem::size_of_val(part) as u64,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        );
        ctx.queue.write_buffer(&buf, 0, bytemuck::cast_slice(part));
        let mut out: Vec<ExtraBuffer<'c>> = vec![buf.into()];
        if area {
            let params = AreaParams {
                lut_row0: r0,
                lut_height: lut.height,
                max_footprint: opts.max_footprint as f32,
                blend: crate::footprint::BLEND as f32,
            };
            out.push(ctx.uniform("area params", &params).into());
        }
        Ok(out)
    };
    // The area kernel's bilinear part is the bilinear pipeline's arithmetic.
    let bilinear = SampleOptions {
        interp: Interp::Bilinear,
        ..*opts
    };
    f(&SamplerJob {
        kernel: if area {
            &shaders::REMAP_AREA
        } else {
            &shaders::REMAP
        },
        src,
        out_width: lut.width,
        out_height: lut.height,
        opts: if area { &bilinear } else { opts },
        dst,
        source_rows: &source_rows,
        // The halo: two rows more than the band's (the planner sizes by the band's rows).
        extra_bytes_per_row: (w * entry_bytes * if area { 3 } else { 1 }) as u64,
        extra: &extra,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Interp;

    #[test]
    fn lut_rows_follow_the_border() -> Result<()> {
        let opts = |interp, border| SampleOptions {
            interp,
            border,
            fill: [0.0; 4],
            max_footprint: crate::footprint::DEFAULT_MAX_FOOTPRINT,
        };
        let lut = RemapLut::new(
            3,
            1,
            vec![[1.0, -10.5], [crate::image::NO_SOURCE; 2], [1.0, 2.0]],
        )?;
        let rows = |o: &SampleOptions| lut_source_rows(&lut, 10, 20, o, 0, 1);
        // Constant: -10.5 reads nothing; 2.0 bilinear reads rows 2, 3 (+-1 margin: 1..=4).
        assert_eq!(
            rows(&opts(Interp::Bilinear, Border::Constant)),
            Some((1, 4))
        );
        // Replicate: row 0 too.
        assert_eq!(
            rows(&opts(Interp::Bilinear, Border::Replicate)),
            Some((0, 5))
        );
        // Reflect: -11..=-10 (with margin -12..=-9) -> rows 8..=11.
        assert_eq!(
            rows(&opts(Interp::Bilinear, Border::Reflect)),
            Some((1, 11))
        );
        // Transparent: -10.5 is outside, so only the last entry.
        assert_eq!(
            rows(&opts(Interp::Bicubic, Border::Transparent)),
            Some((0, 6))
        );
        Ok(())
    }
}
