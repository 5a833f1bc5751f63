//! f64 twin of `shaders/remap.wgsl`.

use crate::error::Result;
use crate::footprint;
use crate::image::{quantize, ImageBuf, ImageRef, Interp, RemapLut, SampleOptions};

use super::sample::Sampler;

/// Remaps a checked `src` through a checked `lut`: output pixel (col x, row y) samples the
/// source at `lut.at(x, y)` = (col, row), pixel centres at integers (OpenCV `remap`), per
/// `opts` (see [`crate::image::SampleOptions`]; NaN or [`crate::image::NO_SOURCE`] entries
/// read the fill value, or keep the destination pixel under
/// [`Border::Transparent`](crate::image::Border::Transparent)). Integer formats are rounded
/// half up and clamped ([`quantize`]). The output has the LUT's size and the source's format
/// and starts as `dst` (or zeros); only a Transparent border leaves pixels of it.
pub(super) fn remap(
    src: ImageRef<'_>,
    lut: &RemapLut,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
) -> Result<ImageBuf> {
    let mut out = crate::kernels::initial_output(src, lut.width, lut.height, opts, dst)?;
    let sampler = Sampler::new(src, opts);
    let channels = src.format.channels();
    let mut px = [0.0; 4];
    let area = opts.interp == Interp::Area;
    let (w, h) = (lut.width as usize, lut.height as usize);
    for y in 0..lut.height {
        for x in 0..lut.width {
            let [col, row] = lut.at(x, y);
            let (col, row) = (f64::from(col), f64::from(row));
            let written = if area {
                let e = footprint::jacobian::<f64>(&lut.map, w, h, x as usize, y as usize)
                    .and_then(|j| footprint::box_filter(j, opts.max_footprint));
                sampler.sample_area(col, row, e.as_ref(), &mut px)
            } else {
                sampler.sample(col, row, &mut px)
            };
            if written {
                for (c, v) in px.iter().enumerate().take(channels as usize) {
                    out.set(x, y, c as u32, quantize(src.format, *v));
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::{Border, PixelFormat, NO_SOURCE};

    /// A 4 x 3 gray f32 image with value 10 * row + col (a plane: every interpolation of a
    /// plane inside the image is exact).
    fn plane() -> ImageBuf {
        let mut img = ImageBuf::new(4, 3, PixelFormat::GrayF32).unwrap();
        for y in 0..3 {
            for x in 0..4 {
                img.set(x, y, 0, f64::from(10 * y + x));
            }
        }
        img
    }

    fn one(src: ImageRef<'_>, col: f32, row: f32, interp: Interp, border: Border) -> f64 {
        let lut = RemapLut::new(1, 1, vec![[col, row]]).unwrap();
        let opts = SampleOptions {
            interp,
            border,
            fill: [-1.0; 4],
            max_footprint: crate::footprint::DEFAULT_MAX_FOOTPRINT,
        };
        remap(src, &lut, &opts, None).unwrap().get(0, 0, 0)
    }

    #[test]
    fn nearest_rounds_half_up() {
        let p = plane();
        let n = |c, r| one(p.as_image_ref(), c, r, Interp::Nearest, Border::Constant);
        assert_eq!(n(1.0, 1.0), 11.0);
        assert_eq!(n(1.49, 0.5), 11.0);
        assert_eq!(n(1.5, 0.49), 2.0);
        assert_eq!(n(-0.5, 0.0), 0.0); // rounds to 0: inside
        assert_eq!(n(-0.51, 0.0), -1.0); // rounds to -1: fill
        assert_eq!(n(3.49, 2.49), 23.0);
        assert_eq!(n(3.5, 2.0), -1.0);
        // The largest f32 below 0.5 rounds down (no f32 `c + 0.5` rounding on the way).
        assert_eq!(n(0.499_999_97, 0.0), 0.0);
    }

    #[test]
    fn bilinear_by_hand() {
        let p = plane();
        let b = |c, r, border| one(p.as_image_ref(), c, r, Interp::Bilinear, border);
        // Inside, a plane is reproduced exactly.
        assert_eq!(b(1.25, 0.5, Border::Constant), 6.25);
        assert_eq!(b(2.0, 2.0, Border::Constant), 22.0);
        // (2.5, 1.5): 0.25 * (12 + 13 + 22 + 23) = 17.5.
        assert_eq!(b(2.5, 1.5, Border::Constant), 17.5);
        // (3.5, 0): half of pixel 3 and half the fill -1: 1.
        assert_eq!(b(3.5, 0.0, Border::Constant), 1.0);
        // Replicate: pixel 3 twice.
        assert_eq!(b(3.5, 0.0, Border::Replicate), 3.0);
        // (-0.25, 0): Reflect reads index -1 as 0 -> 0; Constant 0.25 * -1 + 0.75 * 0.
        assert_eq!(b(-0.25, 0.0, Border::Reflect), 0.0);
        assert_eq!(b(-0.25, 0.0, Border::Constant), -0.25);
    }

    #[test]
    fn bicubic_by_hand() {
        // A row 0, 0, 10, 0, 0 (5 x 1): at col 1.5 the neighbours 0..3 are 0, 0, 10, 0 with
        // weights w(1.5), w(0.5), w(0.5), w(1.5) = -0.09375, 0.59375, 0.59375, -0.09375;
        // rows all read row 0 (Replicate), whose weights sum to 1.
        let mut img = ImageBuf::new(5, 1, PixelFormat::GrayF32).unwrap();
        img.set(2, 0, 0, 10.0);
        let c = |col, border| one(img.as_image_ref(), col, 0.0, Interp::Bicubic, border);
        assert!((c(1.5, Border::Replicate) - 5.9375).abs() < 1e-12);
        assert!((c(2.5, Border::Replicate) - 5.9375).abs() < 1e-12);
        // At 0.5 and 3.5 the 10 is the outer neighbour: 10 * -0.09375.
        assert!((c(0.5, Border::Replicate) + 0.9375).abs() < 1e-12);
        assert!((c(3.5, Border::Replicate) + 0.9375).abs() < 1e-12);
        assert_eq!(c(2.0, Border::Replicate), 10.0);
        // Constant fill -1 above and below: row weights at row 0 are 0, 1, 0, 0, so exact.
        assert_eq!(c(2.0, Border::Constant), 10.0);
        // The plane 10 row + col at (1.3, 1): weights of cols 0..3 are w(1.3), w(0.3), w(0.7),
        // w(1.7) = -0.11025, 0.83125, 0.32625, -0.04725, so 10 + 0.83125 + 2 * 0.32625 - 3 *
        // 0.04725 = 11.342 (a = -0.75 does not reproduce linear functions, only constants).
        // Row 3 (fill) has weight w(2) = 0. Tolerance: 1.3 is not exact in f32.
        let p = plane();
        let v = one(
            p.as_image_ref(),
            1.3,
            1.0,
            Interp::Bicubic,
            Border::Constant,
        );
        assert!((v - 11.342).abs() < 1e-6, "{v}");
    }

    #[test]
    fn transparent_keeps_dst_outside_the_centre_rectangle() -> Result<()> {
        let p = plane();
        let lut = RemapLut::new(
            5,
            1,
            vec![
                [-0.01, 0.0],
                [3.0, 2.0],
                [3.01, 1.0],
                [NO_SOURCE, NO_SOURCE],
                [0.5, f32::NAN],
            ],
        )?;
        let mut dst = ImageBuf::new(5, 1, PixelFormat::GrayF32)?;
        for x in 0..5 {
            dst.set(x, 0, 0, 100.0 + f64::from(x));
        }
        let opts = SampleOptions {
            interp: Interp::Bicubic,
            border: Border::Transparent,
            fill: [7.0; 4],
            max_footprint: crate::footprint::DEFAULT_MAX_FOOTPRINT,
        };
        let out = remap(p.as_image_ref(), &lut, &opts, Some(&dst))?;
        let got: Vec<f64> = (0..5).map(|x| out.get(x, 0, 0)).collect();
        assert_eq!(got, vec![100.0, 23.0, 102.0, 103.0, 104.0]);
        let zero = remap(p.as_image_ref(), &lut, &opts, None)?;
        assert_eq!(zero.get(0, 0, 0), 0.0);
        Ok(())
    }

    #[test]
    fn no_source_and_nan_read_the_fill() -> Result<()> {
        let p = plane();
        for border in [Border::Constant, Border::Replicate, Border::Reflect] {
            for (c, r) in [(NO_SOURCE, NO_SOURCE), (f32::NAN, 1.0), (1.0, f32::NAN)] {
                assert_eq!(one(p.as_image_ref(), c, r, Interp::Bilinear, border), -1.0);
            }
        }
        // Infinities are far outside: Replicate gives the edge.
        assert_eq!(
            one(
                p.as_image_ref(),
                f32::INFINITY,
                1.0,
                Interp::Bilinear,
                Border::Replicate
            ),
            13.0
        );
        Ok(())
    }

    #[test]
    fn integer_formats_round_half_up_and_clamp() -> Result<()> {
        let src = ImageBuf::from_bytes(2, 1, PixelFormat::Gray8, vec![10, 11])?;
        let lut = RemapLut::new(3, 1, vec![[0.5, 0.0], [0.49, 0.0], [5.0, 0.0]])?;
        let opts = SampleOptions {
            fill: [300.0; 4],
            ..Default::default()
        };
        let out = remap(src.as_image_ref(), &lut, &opts, None)?;
        assert_eq!(out.data, vec![11, 10, 255]);
        Ok(())
    }

    #[test]
    fn a_footprint_wholly_outside_reads_exactly_the_fill() -> Result<()> {
        // 128.5 rounds to 129 only if it arrives exactly (not as 128.5 * sum of 16 weights).
        let src = ImageBuf::from_bytes(3, 2, PixelFormat::Gray8, vec![0; 6])?;
        let lut = RemapLut::new(3, 1, vec![[-10.3, 0.7], [1.2, 5.01], [4.3, 1.0]])?;
        for interp in [Interp::Nearest, Interp::Bilinear, Interp::Bicubic] {
            let opts = SampleOptions {
                interp,
                border: Border::Constant,
                fill: [128.5; 4],
                max_footprint: crate::footprint::DEFAULT_MAX_FOOTPRINT,
            };
            assert_eq!(
                remap(src.as_image_ref(), &lut, &opts, None)?.data,
                vec![129; 3],
                "{interp:?}"
            );
        }
        Ok(())
    }

    /// A `w` x `h` LUT of `f(x, y)`.
    fn lut_of(w: u32, h: u32, f: impl Fn(f32, f32) -> [f32; 2]) -> RemapLut {
        let map = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(x as f32, y as f32))
            .collect();
        RemapLut::new(w, h, map).unwrap()
    }

    /// A gray 8-bit image from `f(col, row)` in 0..1.
    fn gray(w: u32, h: u32, f: impl Fn(f64, f64) -> f64) -> ImageBuf {
        let mut img = ImageBuf::new(w, h, PixelFormat::Gray8).unwrap();
        for y in 0..h {
            for x in 0..w {
                img.set(
                    x,
                    y,
                    0,
                    quantize(img.format, 255.0 * f(f64::from(x), f64::from(y))),
                );
            }
        }
        img
    }

    fn area_opts(interp: Interp, border: Border) -> SampleOptions {
        SampleOptions {
            interp,
            border,
            fill: [9.0; 4],
            ..Default::default()
        }
    }

    #[test]
    fn area_is_bilinear_exactly_where_the_view_does_not_minify() -> Result<()> {
        // A rotation by 20 degrees with scale 0.9 (singular values 0.9 < 1) over a noisy
        // texture, running off the image on two sides, under every border.
        let src = gray(40, 30, |x, y| {
            ((x * 12.9898 + y * 78.233).sin() * 43758.5).fract().abs()
        });
        let (s, c) = 20f32.to_radians().sin_cos();
        let lut = lut_of(48, 36, |x, y| {
            let (x, y) = (0.9 * x - 3.0, 0.9 * y - 2.0);
            [c * x - s * y + 5.0, s * x + c * y]
        });
        for border in [
            Border::Constant,
            Border::Replicate,
            Border::Reflect,
            Border::Transparent,
        ] {
            let a = remap(
                src.as_image_ref(),
                &lut,
                &area_opts(Interp::Area, border),
                None,
            )?;
            let b = remap(
                src.as_image_ref(),
                &lut,
                &area_opts(Interp::Bilinear, border),
                None,
            )?;
            assert_eq!(a, b, "{border:?}");
        }
        Ok(())
    }

    #[test]
    fn area_keeps_a_constant_image_constant() -> Result<()> {
        // 4x and 11x downscales, rotated, partly outside under Replicate/Reflect.
        let src = gray(64, 48, |_, _| 77.0 / 255.0);
        for k in [4.0f32, 11.0] {
            let lut = lut_of(12, 9, |x, y| {
                [k * x - 0.3 * k * y + 1.7, 0.3 * k * x + k * y - 2.2]
            });
            for border in [Border::Replicate, Border::Reflect] {
                let out = remap(
                    src.as_image_ref(),
                    &lut,
                    &area_opts(Interp::Area, border),
                    None,
                )?;
                assert!(
                    out.data.iter().all(|&v| v == 77),
                    "{k} {border:?}: {:?}",
                    out.data
                );
            }
        }
        Ok(())
    }

    #[test]
    fn area_averages_a_checkerboard_that_bilinear_aliases() -> Result<()> {
        // One-pixel checks sampled every 4 pixels on pixel centres: bilinear sees one colour
        // (full aliasing), the area filter the mean.
        let src = gray(64, 64, |x, y| ((x + y) as i64 % 2) as f64);
        let lut = lut_of(14, 14, |x, y| [4.0 * x + 4.0, 4.0 * y + 4.0]);
        let b = remap(
            src.as_image_ref(),
            &lut,
            &area_opts(Interp::Bilinear, Border::Reflect),
            None,
        )?;
        assert!(b.data.iter().all(|&v| v == 0), "{:?}", b.data);
        let a = remap(
            src.as_image_ref(),
            &lut,
            &area_opts(Interp::Area, Border::Reflect),
            None,
        )?;
        for &v in &a.data {
            assert!((i32::from(v) - 128).abs() <= 8, "{:?}", a.data);
        }
        Ok(())
    }

    #[test]
    fn area_follows_the_box_average_of_a_zone_plate() -> Result<()> {
        // A zone plate up to 0.45 cycles/pixel at the corner, 4x downscaled: against the mean
        // of each 4 x 4 block (the box filter), the area filter's RMS error is less than half
        // bilinear's.
        let n = 128u32;
        let zp = |x: f64, y: f64| {
            0.5 + 0.5 * (std::f64::consts::PI * 0.45 * (x * x + y * y) / f64::from(n)).cos()
        };
        let src = gray(n, n, zp);
        let m = n / 4;
        let lut = lut_of(m, m, |x, y| [4.0 * x + 1.5, 4.0 * y + 1.5]);
        let rms = |img: &ImageBuf| {
            let mut e = 0.0;
            for y in 0..m {
                for x in 0..m {
                    let mut box_mean = 0.0;
                    for j in 0..4 {
                        for i in 0..4 {
                            box_mean += src.get(4 * x + i, 4 * y + j, 0) / 16.0;
                        }
                    }
                    e += (img.get(x, y, 0) - box_mean).powi(2);
                }
            }
            (e / f64::from(m * m)).sqrt()
        };
        let a = rms(&remap(
            src.as_image_ref(),
            &lut,
            &area_opts(Interp::Area, Border::Reflect),
            None,
        )?);
        let b = rms(&remap(
            src.as_image_ref(),
            &lut,
            &area_opts(Interp::Bilinear, Border::Reflect),
            None,
        )?);
        assert!(a < 0.5 * b, "area {a} bilinear {b}");
        Ok(())
    }

    #[test]
    fn a_degenerate_lut_reads_a_bounded_box() -> Result<()> {
        // Jumps of 1e6 pixels between neighbours, infinities and no-source entries: the
        // footprint is clamped, the result the edge's value (Replicate) or the fill.
        let src = gray(16, 16, |x, _| x / 15.0);
        let lut = RemapLut::new(
            4,
            1,
            vec![
                [3.0, 3.0],
                [1e6, 3.0],
                [f32::INFINITY, 2.0],
                [NO_SOURCE, NO_SOURCE],
            ],
        )?;
        let out = remap(
            src.as_image_ref(),
            &lut,
            &area_opts(Interp::Area, Border::Replicate),
            None,
        )?;
        assert_eq!(out.data[1..], [255, 255, 9]);
        let bad = SampleOptions {
            max_footprint: 0.5,
            ..Default::default()
        };
        assert!(bad.validate(PixelFormat::Gray8).is_err());
        Ok(())
    }
}
