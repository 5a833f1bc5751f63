//! The GPU remap against its f64 CPU twin over whole images: every format x interpolation x
//! border, with a LUT mixing a smooth warp, points outside on all sides, exact integers, exact
//! edges, far-away points, NO_SOURCE and NaN; tiling under a small binding limit gives the same
//! bytes as one tile; bad input gives errors.

mod common;

use omniwarp::gpu::{remap, GpuContext, GpuOptions};
use omniwarp::image::{Border, ImageBuf, Interp, PixelFormat, RemapLut, SampleOptions, NO_SOURCE};
use omniwarp::Error;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// 8- and 16-bit outputs: the GPU sums in f32 (|error| < 1e-4 of a level here), so its value
/// can round to the other side of a .5 boundary than the f64 twin's: at most 1 level apart
/// (the bound for 8-bit bilinear against exact f64 bilinear).
const INT_TOL_LEVELS: f64 = 1.0;

/// Gray f32 outputs: up to 16 f32 products and sums, each rounding by 2^-24 relative, of
/// weights whose absolute sum is at most 1.89 (bicubic at t = 0.5 in both axes) times values up
/// to the image's largest |value| S: |error| <= about 20 * 1.89 * 6e-8 * S = 2.3e-6 S, plus half
/// an f32 ulp for the twin's final rounding. 1e-5 S leaves room for other drivers' FMA use.
const F32_REL_TOL: f64 = 1e-5;

const INTERPS: [Interp; 3] = [Interp::Nearest, Interp::Bilinear, Interp::Bicubic];
const BORDERS: [Border; 4] = [
    Border::Constant,
    Border::Replicate,
    Border::Reflect,
    Border::Transparent,
];

/// splitmix64: reproducible content without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// Random content; gray f32 samples uniform in [-100, 100).
fn random_image(w: u32, h: u32, format: PixelFormat, seed: u64) -> ImageBuf {
    let mut rng = Rng(seed);
    let mut img = ImageBuf::new(w, h, format).expect("valid size");
    if format == PixelFormat::GrayF32 {
        for px in img.data.chunks_exact_mut(4) {
            px.copy_from_slice(&((rng.unit() * 200.0 - 100.0) as f32).to_le_bytes());
        }
    } else {
        img.data.iter_mut().for_each(|b| *b = rng.next() as u8);
    }
    img
}

/// The fill used for `format`: values off the integer grid, out of range and negative.
fn fill(format: PixelFormat) -> [f64; 4] {
    match format {
        PixelFormat::GrayF32 => [-37.25, 0.0, 0.0, 0.0],
        _ => [37.0, 128.5, 300.0, -5.0],
    }
}

/// A LUT of `w` x `h` output pixels into a `sw` x `sh` source mixing every kind of point.
fn mixed_lut(w: u32, h: u32, sw: u32, sh: u32, seed: u64) -> RemapLut {
    let mut rng = Rng(seed);
    let (fw, fh) = (f64::from(sw), f64::from(sh));
    let mut map = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let u = f64::from(x) / f64::from(w - 1);
            let v = f64::from(y) / f64::from(h - 1);
            let int_in = |rng: &mut Rng, n: u32| rng.below(u64::from(n) + 6) as f64 - 3.0;
            let p: [f64; 2] = match rng.below(100) {
                0..=2 => [f64::from(NO_SOURCE); 2],
                3 => [f64::NAN, fh * v],
                4 => [fw * u, f64::NAN],
                // Exact integers from -3 to W + 2.
                5..=11 => [int_in(&mut rng, sw), int_in(&mut rng, sh)],
                // Exact edges and the half-pixel lines around them.
                12..=17 => {
                    let edge = |rng: &mut Rng, n: f64| {
                        [0.0, n - 1.0, -0.5, n - 0.5, 0.5, n - 1.5][rng.below(6) as usize]
                    };
                    if rng.below(2) == 0 {
                        [edge(&mut rng, fw), (rng.unit() * fh).floor()]
                    } else {
                        [rng.unit() * fw, edge(&mut rng, fh)]
                    }
                }
                // Far outside (repeated reflection), infinities.
                18 => [-5000.25, 3.0 * fh + 0.75],
                19 => [f64::INFINITY, fh * v],
                20 => [fw * u, f64::NEG_INFINITY],
                21 => [1e9, -1e9],
                // Where f32 `c + 0.5` rounds up: just below 0.5, and odd integers above 2^23
                // (whose Reflect image depends on the exact index).
                22 => [f64::from(f32::from_bits(0.5f32.to_bits() - 1)); 2],
                23 => [8_388_609.0, -8_388_611.0],
                // A smooth warp overshooting the image by 15 % on every side.
                _ => {
                    let a = 0.1 * (v - 0.5);
                    let (s, c) = a.sin_cos();
                    let (du, dv) = (1.3 * (u - 0.5), 1.3 * (v - 0.5));
                    [
                        fw * (0.5 + c * du - s * dv) + 4.0 * (6.0 * v).sin(),
                        fh * (0.5 + s * du + c * dv) + 3.0 * (5.0 * u).cos(),
                    ]
                }
            };
            map.push([p[0] as f32, p[1] as f32]);
        }
    }
    RemapLut::new(w, h, map).expect("valid LUT")
}

/// The worst difference of a case: (difference, x, y, channel, GPU value, CPU value), and the
/// number of samples that differ at all.
type Worst = ((f64, u32, u32, u32, f64, f64), usize);

/// Compares two images of the same shape; `Err` names the worst pixel when it is over the
/// format's tolerance.
fn compare(what: &str, gpu: &ImageBuf, cpu: &ImageBuf, src: &ImageBuf) -> Result<Worst, String> {
    if (gpu.width, gpu.height, gpu.format) != (cpu.width, cpu.height, cpu.format) {
        return Err(format!(
            "{what}: GPU {}x{} {:?} vs CPU {}x{} {:?}",
            gpu.width, gpu.height, gpu.format, cpu.width, cpu.height, cpu.format
        ));
    }
    let f = gpu.format;
    let tol = match f.max_value() {
        Some(_) => INT_TOL_LEVELS,
        None => {
            let mut scale = fill(f)[0].abs();
            for x in 0..src.width {
                for y in 0..src.height {
                    scale = scale.max(src.get(x, y, 0).abs());
                }
            }
            F32_REL_TOL * scale
        }
    };
    let mut worst = (0.0, 0, 0, 0, 0.0, 0.0);
    let mut differ = 0;
    for y in 0..gpu.height {
        for x in 0..gpu.width {
            for c in 0..f.channels() {
                let (g, e) = (gpu.get(x, y, c), cpu.get(x, y, c));
                let d = if g.is_nan() && e.is_nan() {
                    0.0
                } else if g.is_nan() || e.is_nan() {
                    f64::INFINITY
                } else {
                    (g - e).abs()
                };
                differ += usize::from(d > 0.0);
                if d > worst.0 {
                    worst = (d, x, y, c, g, e);
                }
            }
        }
    }
    let (d, x, y, c, g, e) = worst;
    if d > tol {
        return Err(format!(
            "{what}: pixel (x {x}, y {y}) channel {c}: GPU {g} vs CPU {e}, |difference| {d:e} > \
             tolerance {tol:e}"
        ));
    }
    Ok((worst, differ))
}

fn opts(format: PixelFormat, interp: Interp, border: Border) -> SampleOptions {
    SampleOptions {
        interp,
        border,
        fill: fill(format),
    }
}

/// Every format x interp x border on a 203 x 157 source (rows not word-aligned) and a 201 x 149
/// output; Transparent runs over a random destination.
#[test]
fn gpu_matches_the_cpu_twin_for_every_format_interp_and_border() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let (sw, sh, w, h) = (203, 157, 201, 149);
    let lut = mixed_lut(w, h, sw, sh, 7);
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(sw, sh, format, 100 + k as u64);
        let dst = random_image(w, h, format, 200 + k as u64);
        let mut line = format!("{format:?}: worst |GPU - CPU| (samples differing of {})", {
            w * h * format.channels() * BORDERS.len() as u32
        });
        for interp in INTERPS {
            let (mut worst, mut differ) = (0.0f64, 0);
            for border in BORDERS {
                let o = opts(format, interp, border);
                let what = format!("{format:?} {interp:?} {border:?}");
                let gpu = remap::remap(ctx, &src, &lut, &o, Some(&dst))?;
                let cpu = omniwarp::cpu::remap(&src, &lut, &o, Some(&dst))?;
                let ((d, ..), n) = compare(&what, &gpu, &cpu, &src)?;
                worst = worst.max(d);
                differ += n;
            }
            line += &format!(" {interp:?} {worst:.3e} ({differ})");
        }
        println!("{line}");
    }
    Ok(())
}

/// A 1024 x 768 image per format, one interp/border pair each plus Transparent without a
/// destination.
#[test]
fn gpu_matches_the_cpu_twin_on_a_1024_x_768_image() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let (w, h) = (1024, 768);
    let lut = mixed_lut(w, h, w, h, 11);
    let cases = [
        (Interp::Bilinear, Border::Constant),
        (Interp::Bicubic, Border::Reflect),
        (Interp::Nearest, Border::Transparent),
    ];
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(w, h, format, 300 + k as u64);
        let (interp, border) = cases[k % cases.len()];
        let o = opts(format, interp, border);
        let gpu = remap::remap(ctx, &src, &lut, &o, None)?;
        let cpu = omniwarp::cpu::remap(&src, &lut, &o, None)?;
        let what = format!("1024x768 {format:?} {interp:?} {border:?}");
        let ((d, ..), differ) = compare(&what, &gpu, &cpu, &src)?;
        let samples = w * h * format.channels();
        println!("{what}: worst |GPU - CPU| {d:.3e} ({differ} of {samples} samples differ)");
    }
    Ok(())
}

/// On the half-pixel grid every weight is a short binary fraction (bilinear 1/2, 1/4; bicubic
/// 19/32, -3/32), so the f32 sums are exact wherever they need at most 24 bits: 8-bit formats
/// with every interpolation, 16-bit ones with nearest and bilinear. There the GPU must give the
/// twin's bytes exactly, .5 ties (rounded half up) included.
#[test]
fn half_pixel_grid_gives_identical_bytes() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let (sw, sh) = (23, 17);
    let (w, h) = (2 * sw + 13, 2 * sh + 13);
    let map = (0..h)
        .flat_map(|y| (0..w).map(move |x| [x as f32 / 2.0 - 3.5, y as f32 / 2.0 - 3.0]))
        .collect();
    let lut = RemapLut::new(w, h, map)?;
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let interps: &[Interp] = match format.sample_bytes() {
            1 => &INTERPS,
            2 => &INTERPS[..2],
            _ => &[],
        };
        let src = random_image(sw, sh, format, 600 + k as u64);
        for &interp in interps {
            for border in BORDERS {
                let o = opts(format, interp, border);
                let gpu = remap::remap(ctx, &src, &lut, &o, None)?;
                let cpu = omniwarp::cpu::remap(&src, &lut, &o, None)?;
                if gpu.data != cpu.data {
                    let what = format!("{format:?} {interp:?} {border:?}");
                    let msg = match compare(&what, &gpu, &cpu, &src) {
                        Ok(((d, x, y, c, g, e), _)) => format!(
                            "{what}: bytes differ; worst at (x {x}, y {y}) channel {c}: GPU {g} \
                             vs CPU {e} (difference {d})"
                        ),
                        Err(msg) => msg,
                    };
                    return Err(msg.into());
                }
            }
        }
    }
    Ok(())
}

/// A smooth LUT whose bands read only nearby source rows: cols outside on both sides, rows a
/// little outside at the top and bottom, NO_SOURCE and NaN sprinkled in.
fn local_lut(w: u32, h: u32, sw: u32, sh: u32) -> RemapLut {
    let mut rng = Rng(5);
    let mut map = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let u = f64::from(x) / f64::from(w - 1);
            let v = f64::from(y) / f64::from(h - 1);
            let warp = [
                -10.0 + u * (f64::from(sw) + 20.0),
                -3.0 + v * (f64::from(sh) + 6.0) + 1.5 * (7.0 * u).sin(),
            ];
            let p = match rng.below(50) {
                0 => [f64::from(NO_SOURCE); 2],
                1 => [f64::NAN, 0.0],
                2 => warp.map(f64::round),
                _ => warp,
            };
            map.push([p[0] as f32, p[1] as f32]);
        }
    }
    RemapLut::new(w, h, map).expect("valid LUT")
}

/// Binding limit of the tiling test: below the source, the output and the LUT of every format
/// (smallest: Gray8, 31.9 KB and 29.9 KB; the LUT is 240 KB), so each is split over tiles.
const SMALL_BINDING: u64 = 16 * 1024;

#[test]
fn tiles_give_the_same_bytes_as_one_tile() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let small = GpuContext::new(&GpuOptions {
        max_binding_bytes: Some(SMALL_BINDING),
        ..Default::default()
    })?;
    assert_eq!(small.binding_limit(), SMALL_BINDING);
    let (sw, sh, w, h) = (203, 157, 201, 149);
    let lut = local_lut(w, h, sw, sh);
    let lut_bytes = u64::from(w * h) * 8;
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(sw, sh, format, 400 + k as u64);
        let dst = random_image(w, h, format, 500 + k as u64);
        let (src_bytes, dst_bytes) = (src.data.len() as u64, dst.data.len() as u64);
        assert!(src_bytes.min(dst_bytes).min(lut_bytes) > SMALL_BINDING);
        let mut counts = vec![];
        for interp in INTERPS {
            for border in BORDERS {
                let o = opts(format, interp, border);
                let what = format!("{format:?} {interp:?} {border:?}");
                let tiles = remap::remap_tile_count(&small, &src, &lut, &o)?;
                assert_eq!(remap::remap_tile_count(ctx, &src, &lut, &o)?, 1, "{what}");
                assert!(
                    tiles as u64 >= lut_bytes / SMALL_BINDING,
                    "{what}: {tiles} tiles"
                );
                counts.push(tiles);
                let tiled = remap::remap(&small, &src, &lut, &o, Some(&dst))?;
                let whole = remap::remap(ctx, &src, &lut, &o, Some(&dst))?;
                if let Some(i) = (0..whole.data.len()).find(|&i| tiled.data[i] != whole.data[i]) {
                    let px = i / format.pixel_bytes() as usize;
                    return Err(format!(
                        "{what}: tiled and untiled differ first at pixel (x {}, y {}), byte {i}",
                        px % w as usize,
                        px / w as usize
                    )
                    .into());
                }
            }
        }
        println!(
            "tiling {format:?}: source {src_bytes} B, output {dst_bytes} B, LUT {lut_bytes} B, \
             limit {SMALL_BINDING} B: {}..={} tiles, identical bytes",
            counts.iter().min().unwrap_or(&0),
            counts.iter().max().unwrap_or(&0)
        );
    }
    Ok(())
}

#[test]
fn a_source_window_over_the_limit_is_a_clear_error() -> TestResult {
    let Some(_) = common::gpu() else {
        return Ok(());
    };
    let small = GpuContext::new(&GpuOptions {
        max_binding_bytes: Some(SMALL_BINDING),
        ..Default::default()
    })?;
    let src = random_image(203, 157, PixelFormat::Rgba8, 1);
    // Every output row reads a column of the whole source: 157 rows x 812 B > 16 KiB.
    let map = (0..157 * 8).map(|i| [50.0, (i % 157) as f32]).collect();
    let lut = RemapLut::new(157, 8, map)?;
    match remap::remap(&small, &src, &lut, &SampleOptions::default(), None) {
        Err(Error::Gpu(msg)) => assert!(msg.contains("source window"), "{msg}"),
        other => panic!("expected Error::Gpu about the source window, got {other:?}"),
    }
    Ok(())
}

#[test]
fn bad_destinations_are_errors_on_the_gpu_too() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let src = random_image(20, 10, PixelFormat::Rgb8, 1);
    let lut = mixed_lut(8, 6, 20, 10, 2);
    let o = opts(PixelFormat::Rgb8, Interp::Bilinear, Border::Transparent);
    for dst in [
        ImageBuf::new(8, 7, PixelFormat::Rgb8)?,
        ImageBuf::new(8, 6, PixelFormat::Rgba8)?,
    ] {
        assert!(remap::remap(ctx, &src, &lut, &o, Some(&dst)).is_err());
        assert!(omniwarp::cpu::remap(&src, &lut, &o, Some(&dst)).is_err());
    }
    let mut broken = src.clone();
    broken.data.truncate(7);
    assert!(remap::remap(ctx, &broken, &lut, &o, None).is_err());
    let mut short = lut.clone();
    short.map.pop();
    assert!(remap::remap(ctx, &src, &short, &o, None).is_err());
    Ok(())
}
