//! f64 twin of `shaders/common/sample.wgsl`: nearest / bilinear / bicubic sampling of an
//! [`ImageBuf`] at a (col, row) point, with the border rules of [`crate::sampling`]. Shared by
//! every sampling kernel's twin.
//!
//! The contract (identical on the GPU):
//! - pixel centres lie at integer coordinates (OpenCV `remap`); values are in the format's
//!   units (0..255, 0..65535, raw f32);
//! - a point with a NaN coordinate, or a coordinate equal to [`NO_SOURCE`](crate::image::NO_SOURCE), has no source: it
//!   reads the fill value (borders Constant, Replicate, Reflect) or leaves the destination pixel
//!   unchanged (Transparent); no source pixel is read for it;
//! - other coordinates are clamped to +-[`COORD_LIMIT`] (infinities become far outside), then
//!   Nearest takes the pixel at floor(c + 0.5), Bilinear the pixels at floor and floor + 1,
//!   Bicubic OpenCV's a = -0.75 kernel over floor - 1 ..= floor + 2;
//! - a neighbour outside the image reads, per [`Border`]: Constant the fill value (exactly the
//!   fill where the whole footprint is outside), Replicate the
//!   clamped index, Reflect the mirrored index (OpenCV BORDER_REFLECT, repeated for far
//!   indices); Transparent leaves the destination pixel unchanged when the point lies outside
//!   the pixel-centre rectangle [0, W-1] x [0, H-1] and reads neighbours as Replicate inside it.

use crate::footprint::BoxFilter;
use crate::image::{Border, ImageRef, Interp, SampleOptions};
use crate::sampling::{border_index, cubic_weights, footprint, is_no_source, COORD_LIMIT};

/// Samples one (checked) image with fixed options.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sampler<'a> {
    src: ImageRef<'a>,
    opts: SampleOptions,
    channels: usize,
}

impl<'a> Sampler<'a> {
    /// A sampler of `src` (its data length must match its size, as the
    /// engine checks).
    pub(crate) fn new(src: ImageRef<'a>, opts: &SampleOptions) -> Self {
        Sampler {
            src,
            opts: *opts,
            channels: src.format.channels() as usize,
        }
    }

    /// Adds `w` times the pixel at raw index (`ix`, `iy`) (border-mapped) to `acc`.
    fn add(&self, acc: &mut [f64; 4], ix: i64, iy: i64, w: f64) {
        let (width, height) = (i64::from(self.src.width), i64::from(self.src.height));
        let border = self.opts.border;
        match (
            border_index(ix, width, border),
            border_index(iy, height, border),
        ) {
            (Some(x), Some(y)) => {
                for (c, a) in acc.iter_mut().enumerate().take(self.channels) {
                    *a += w * self.src.get(x as u32, y as u32, c as u32);
                }
            }
            _ => {
                for (a, f) in acc.iter_mut().zip(&self.opts.fill).take(self.channels) {
                    *a += w * f;
                }
            }
        }
    }

    /// The value at (`col`, `row`) in `out` (channels beyond the format's are left alone), or
    /// `false` where the destination pixel is to stay unchanged (Transparent border).
    pub(crate) fn sample(&self, col: f64, row: f64, out: &mut [f64; 4]) -> bool {
        let transparent = self.opts.border == Border::Transparent;
        if is_no_source(col, row) {
            *out = self.opts.fill;
            return !transparent;
        }
        let col = col.clamp(-COORD_LIMIT, COORD_LIMIT);
        let row = row.clamp(-COORD_LIMIT, COORD_LIMIT);
        let inside = (0.0..=f64::from(self.src.width - 1)).contains(&col)
            && (0.0..=f64::from(self.src.height - 1)).contains(&row);
        if transparent && !inside {
            return false;
        }
        if self.opts.border == Border::Constant {
            // A footprint wholly outside reads exactly the fill (not fill * sum of weights).
            let (x0, x1) = footprint(col, self.opts.interp);
            let (y0, y1) = footprint(row, self.opts.interp);
            if x1 < 0
                || y1 < 0
                || x0 >= i64::from(self.src.width)
                || y0 >= i64::from(self.src.height)
            {
                *out = self.opts.fill;
                return true;
            }
        }
        *out = [0.0; 4];
        let (fx, fy) = (col.floor(), row.floor());
        let (ix, iy) = (fx as i64, fy as i64);
        let (tx, ty) = (col - fx, row - fy);
        match self.opts.interp {
            Interp::Nearest => {
                let (x, _) = footprint(col, Interp::Nearest);
                let (y, _) = footprint(row, Interp::Nearest);
                self.add(out, x, y, 1.0);
            }
            Interp::Bilinear | Interp::Area => {
                let wx = [1.0 - tx, tx];
                let wy = [1.0 - ty, ty];
                for (j, wy) in wy.iter().enumerate() {
                    for (i, wx) in wx.iter().enumerate() {
                        self.add(out, ix + i as i64, iy + j as i64, wx * wy);
                    }
                }
            }
            Interp::Bicubic => {
                let wx = cubic_weights(tx);
                let wy = cubic_weights(ty);
                for (j, wy) in wy.iter().enumerate() {
                    for (i, wx) in wx.iter().enumerate() {
                        self.add(out, ix - 1 + i as i64, iy - 1 + j as i64, wx * wy);
                    }
                }
            }
        }
        true
    }

    /// [`Interp::Area`] at (`col`, `row`) with the pixel's filter `f` (`None`: bilinear
    /// exactly): bilinear blended with the box mean by `f.t` (see [`crate::footprint`]);
    /// `false` where the destination pixel stays (Transparent), as [`Self::sample`].
    pub(crate) fn sample_area(
        &self,
        col: f64,
        row: f64,
        f: Option<&BoxFilter<f64>>,
        out: &mut [f64; 4],
    ) -> bool {
        let with = |interp, border| Sampler {
            opts: SampleOptions {
                interp,
                border,
                ..self.opts
            },
            ..*self
        };
        if !with(Interp::Bilinear, self.opts.border).sample(col, row, out) {
            return false;
        }
        let Some(f) = f else { return true };
        if is_no_source(col, row) {
            return true;
        }
        let c = [
            col.clamp(-COORD_LIMIT, COORD_LIMIT),
            row.clamp(-COORD_LIMIT, COORD_LIMIT),
        ];
        // The samples read the nearest edge pixel where a Transparent border keeps the pixel
        // only for its own point.
        let border = match self.opts.border {
            Border::Transparent => Border::Replicate,
            b => b,
        };
        let cubic = with(Interp::Bicubic, border);
        let mut acc = [0.0; 4];
        let mut px = [0.0; 4];
        for j in 0..f.n[1] {
            for i in 0..f.n[0] {
                let [x, y] = f.point(c, i, j);
                cubic.sample(x, y, &mut px);
                for (a, v) in acc.iter_mut().zip(px) {
                    *a += v;
                }
            }
        }
        let k = 1.0 / f64::from(f.n[0] * f.n[1]);
        for (o, a) in out.iter_mut().zip(acc).take(self.channels) {
            *o += f.t * (a * k - *o);
        }
        true
    }
}
