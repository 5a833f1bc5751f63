//! The fast native mapping for the toolbox's invpol projection of perspective views: per
//! output row, the rays are linear in the column (computed in f64 at the row's start, stepped
//! in f32), and `world2cam` runs in f32 as array passes over the row, each a branch-free loop
//! that the compiler vectorises (8 lanes where the CPU has AVX2, found at run time; the same
//! IEEE operations, so the same bits, either way). The arithmetic is the GPU kernel's
//! (`shaders/common/camera.wgsl`): a portable atan2 of the off-axis angle and the Clenshaw sum
//! of invpol's Chebyshev series (src/camera/chebyshev.rs), so the accuracy contract is the
//! GPU's (LUT within 1e-3 px of the f64 twin; measured in tests/native.rs and tests/fidelity.rs).

use crate::camera::OcamModel;
use crate::view::{View, ViewKind};

const HALF_PI: f32 = std::f32::consts::FRAC_PI_2;
const PI: f32 = std::f32::consts::PI;
const QUARTER_PI: f32 = std::f32::consts::FRAC_PI_4;
const TAN_PI_8: f32 = 0.414_213_57;

/// The model in the units of the f32 passes.
pub(crate) struct InvpolRows {
    /// invpol's Chebyshev coefficients c_n .. c_1 (Clenshaw order; c_0 is `c0`).
    coeffs: Vec<f32>,
    /// c_0.
    c0: f32,
    /// x = phi * scale - 1 is the Chebyshev variable.
    scale: f32,
    c: f32,
    d: f32,
    e: f32,
    xc: f32,
    yc: f32,
    /// Ray of output pixel (row, col), any scale: `a + row * b + col * s` (fisheye frame).
    a: glam::DVec3,
    b: glam::DVec3,
    s: glam::DVec3,
}

impl InvpolRows {
    /// The fast mapping of `view` (perspective or pinhole: rays linear in the pixel), or `None`
    /// for the other kinds.
    pub(crate) fn new(model: &OcamModel, view: &View) -> Option<Self> {
        let (a, b, s) = linear_rays(view)?;
        let cheb = model.invpol_chebyshev();
        Some(InvpolRows {
            coeffs: cheb.coeffs[1..].iter().rev().map(|&c| c as f32).collect(),
            c0: cheb.coeffs[0] as f32,
            scale: cheb.scale as f32,
            c: model.c as f32,
            d: model.d as f32,
            e: model.e as f32,
            xc: model.xc as f32,
            yc: model.yc as f32,
            a,
            b,
            s,
        })
    }

    super::invpol::avx2_rows!();

    #[inline(always)]
    fn rows_portable(&self, row0: usize, width: usize, out: &mut [[f32; 2]]) {
        let mut x = vec![0f32; width];
        let mut y = vec![0f32; width];
        let mut z = vec![0f32; width];
        let mut t = vec![0f32; width];
        let mut b1 = vec![0f32; width];
        let mut b2 = vec![0f32; width];
        for (k, row) in out.chunks_exact_mut(width).enumerate() {
            row_rays((self.a, self.b, self.s), row0 + k, &mut x, &mut y, &mut z);
            // The Chebyshev variable of the off-axis angle atan2(n, -z), n = |(x, y)|.
            for (((t, x), y), z) in t.iter_mut().zip(&x).zip(&y).zip(&z) {
                *t = atan2_nonneg_y((x * x + y * y).sqrt(), -z) * self.scale - 1.0;
            }
            // Clenshaw: b_k = c_k + 2 x b_{k+1} - b_{k+2}, rho = c_0 + x b_1 - b_2.
            b1.fill(0.0);
            b2.fill(0.0);
            for &c in &self.coeffs {
                for ((b1, b2), t) in b1.iter_mut().zip(b2.iter_mut()).zip(&t) {
                    let b = (t + t) * *b1 - *b2 + c;
                    *b2 = *b1;
                    *b1 = b;
                }
            }
            let rho = &mut b1;
            for ((r, b2), t) in rho.iter_mut().zip(&b2).zip(&t) {
                *r = t * *r - b2 + self.c0;
            }
            for (((o, x), y), r) in row.iter_mut().zip(&x).zip(&y).zip(rho.iter()) {
                let n = (x * x + y * y).sqrt();
                // The z axis maps to the centre.
                let s = if n > 0.0 { r / n } else { 0.0 };
                let (u, v) = (x * s, y * s);
                *o = [u * self.e + v + self.yc, u * self.c + v * self.d + self.xc];
            }
        }
    }
}

/// The `rows` method of a row-pass type over its `rows_portable`: the AVX2 copy where the CPU
/// has it (`rows_portable` is `#[inline(always)]`, so it is compiled again for AVX2 inside
/// `rows_avx2`), else the portable one. A macro, so that every pass gets the very same code.
macro_rules! avx2_rows {
    () => {
        /// The (col, row) of output rows `row0..` into `out` (whole rows of `width`).
        pub(crate) fn rows(&self, row0: usize, width: usize, out: &mut [[f32; 2]]) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                unsafe { self.rows_avx2(row0, width, out) };
                return;
            }
            self.rows_portable(row0, width, out);
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn rows_avx2(&self, row0: usize, width: usize, out: &mut [[f32; 2]]) {
            self.rows_portable(row0, width, out);
        }
    };
}
pub(super) use avx2_rows;

/// The rays of a perspective or pinhole view as an affine function of the output pixel, in
/// the fisheye frame (library axes, any scale): ray = a + row b + col s; `None` for the other
/// kinds.
pub(super) fn linear_rays(view: &View) -> Option<(glam::DVec3, glam::DVec3, glam::DVec3)> {
    // The view's ray in OpenCV axes before normalisation, as an affine function of
    // (row, col): cv = a + row b + col s.
    use glam::DVec3 as V;
    let (a, b, s) = match view.kind {
        ViewKind::PerspectiveSf { sf } => {
            let (w, h) = (view.width as f64, view.height as f64);
            (V::new(-w / 2.0, -h / 2.0, w / sf), V::Y, V::X)
        }
        ViewKind::Pinhole(k) => {
            // y = (row - cy) / fy, x = (col - cx - skew y) / fx, z = 1.
            let (fx, fy) = (k.fx, k.fy);
            (
                V::new((-k.cx + k.skew * k.cy / fy) / fx, -k.cy / fy, 1.0),
                V::new(-k.skew / (fy * fx), 1.0 / fy, 0.0),
                V::new(1.0 / fx, 0.0, 0.0),
            )
        }
        _ => return None,
    };
    // OpenCV axes -> OCamCalib axes (x = cv y, y = cv x, z = -cv z), then the rotation.
    let r = view.rotation.matrix();
    let to_fisheye = |v: V| r * V::new(v.y, v.x, -v.z);
    Some((to_fisheye(a), to_fisheye(b), to_fisheye(s)))
}

/// Output row `row` of a linear ray map: the rays' x, y, z (f64 at the row's start, stepped
/// in f32 along the row).
#[inline(always)]
pub(super) fn row_rays(
    (a, b, s): (glam::DVec3, glam::DVec3, glam::DVec3),
    row: usize,
    x: &mut [f32],
    y: &mut [f32],
    z: &mut [f32],
) {
    let p0 = a + row as f64 * b;
    let (px, py, pz) = (p0.x as f32, p0.y as f32, p0.z as f32);
    let (sx, sy, sz) = (s.x as f32, s.y as f32, s.z as f32);
    for (j, ((x, y), z)) in x.iter_mut().zip(y.iter_mut()).zip(z.iter_mut()).enumerate() {
        let j = j as f32;
        *x = px + j * sx;
        *y = py + j * sy;
        *z = pz + j * sz;
    }
}

/// atan(u) for |u| <= tan(pi/8): the GPU's Taylor series to u^21 by Horner in u^2.
#[inline(always)]
fn atan_small(u: f32) -> f32 {
    let u2 = u * u;
    let mut p = 1.0 / 21.0;
    p = p * u2 - 1.0 / 19.0;
    p = p * u2 + 1.0 / 17.0;
    p = p * u2 - 1.0 / 15.0;
    p = p * u2 + 1.0 / 13.0;
    p = p * u2 - 1.0 / 11.0;
    p = p * u2 + 1.0 / 9.0;
    p = p * u2 - 1.0 / 7.0;
    p = p * u2 + 1.0 / 5.0;
    p = p * u2 - 1.0 / 3.0;
    u + u * u2 * p
}

/// atan2(y, x) for y >= 0 (the GPU's `atan2_accurate`), branch-free so that it vectorises.
#[inline(always)]
pub(super) fn atan2_nonneg_y(y: f32, x: f32) -> f32 {
    let ax = x.abs();
    let hi = ax.max(y);
    let lo = ax.min(y);
    let t = if hi > 0.0 { lo / hi } else { 0.0 };
    let big = t > TAN_PI_8;
    let u = if big { (t - 1.0) / (t + 1.0) } else { t };
    let r = atan_small(u) + if big { QUARTER_PI } else { 0.0 };
    let r = if y > ax { HALF_PI - r } else { r };
    if x < 0.0 {
        PI - r
    } else {
        r
    }
}
