//! Shared fixtures of the sampling tests (tests/remap.rs for the GPU, tests/native.rs for the
//! native CPU path): random images, a LUT that mixes every hard case, the options of a case, and
//! the comparison with the f64 twin that names the worst pixel.
#![allow(dead_code)]

use omniwarp::image::{Border, ImageBuf, Interp, PixelFormat, RemapLut, SampleOptions, NO_SOURCE};

/// 8- and 16-bit outputs: the GPU and native paths sum in f32 (|error| < 1e-4 of a level here), so its value
/// can round to the other side of a .5 boundary than the f64 twin's: at most 1 level apart
/// (the bound for 8-bit bilinear against exact f64 bilinear).
pub const INT_TOL_LEVELS: f64 = 1.0;

/// Gray f32 outputs: up to 16 f32 products and sums, each rounding by 2^-24 relative, of
/// weights whose absolute sum is at most 1.89 (bicubic at t = 0.5 in both axes) times values up
/// to the image's largest |value| S: |error| <= about 20 * 1.89 * 6e-8 * S = 2.3e-6 S, plus half
/// an f32 ulp for the twin's final rounding. 1e-5 S leaves room for other drivers' FMA use.
pub const F32_REL_TOL: f64 = 1e-5;

pub const INTERPS: [Interp; 3] = [Interp::Nearest, Interp::Bilinear, Interp::Bicubic];
pub const BORDERS: [Border; 4] = [
    Border::Constant,
    Border::Replicate,
    Border::Reflect,
    Border::Transparent,
];

/// splitmix64: reproducible content without a dependency.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// Random content; gray f32 samples uniform in [-100, 100).
pub fn random_image(w: u32, h: u32, format: PixelFormat, seed: u64) -> ImageBuf {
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

/// The fill used for `format`: the extremes of the integer formats' range (the engines
/// reject fills a format cannot hold), a negative value off the grid for f32.
pub fn fill(format: PixelFormat) -> [f64; 4] {
    match format {
        PixelFormat::GrayF32 => [-37.25, 0.0, 0.0, 0.0],
        _ => [37.0, 128.0, f64::from(u8::MAX), 0.0],
    }
}

/// A LUT of `w` x `h` output pixels into a `sw` x `sh` source mixing every kind of point.
pub fn mixed_lut(w: u32, h: u32, sw: u32, sh: u32, seed: u64) -> RemapLut {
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

/// The worst difference of a case: (difference, x, y, channel, tested value, f64 twin value), and the
/// number of samples that differ at all.
pub type Worst = ((f64, u32, u32, u32, f64, f64), usize);

/// Compares two images of the same shape; `Err` names the worst pixel when it is over the
/// format's tolerance.
pub fn compare(
    what: &str,
    got: &ImageBuf,
    cpu: &ImageBuf,
    src: &ImageBuf,
) -> Result<Worst, String> {
    if (got.width, got.height, got.format) != (cpu.width, cpu.height, cpu.format) {
        return Err(format!(
            "{what}: tested {}x{} {:?} vs CPU {}x{} {:?}",
            got.width, got.height, got.format, cpu.width, cpu.height, cpu.format
        ));
    }
    let f = got.format;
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
    for y in 0..got.height {
        for x in 0..got.width {
            for c in 0..f.channels() {
                let (g, e) = (got.get(x, y, c), cpu.get(x, y, c));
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
            "{what}: pixel (x {x}, y {y}) channel {c}: tested {g} vs f64 twin {e}, |difference| {d:e} > \
             tolerance {tol:e}"
        ));
    }
    Ok((worst, differ))
}

pub fn opts(format: PixelFormat, interp: Interp, border: Border) -> SampleOptions {
    SampleOptions {
        interp,
        border,
        fill: fill(format),
        max_footprint: omniwarp::footprint::DEFAULT_MAX_FOOTPRINT,
    }
}
