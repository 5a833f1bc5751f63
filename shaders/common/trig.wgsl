// Shared WGSL: sine and cosine with portable arithmetic (the views and the rig surfaces).
// Needs HALF_PI (common/camera.wgsl).

// Cody-Waite split of pi/2 (cephes): q * DP1 and q * DP2 are exact for the small q used here.
const PIO2_DP1: f32 = 1.5703125;
const PIO2_DP2: f32 = 4.837512969970703125e-4;
const PIO2_DP3: f32 = 7.54978995489188216e-8;

// (sin x, cos x) to about 1 ulp for |x| up to a few thousand, with portable arithmetic only
// (WGSL allows the built-ins an absolute error of 2^-11).
fn sincos_accurate(x: f32) -> vec2<f32> {
    let q = round(x / HALF_PI);
    let r = ((x - q * PIO2_DP1) - q * PIO2_DP2) - q * PIO2_DP3;
    let r2 = r * r;
    let s = r + r * r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (1.0 / 362880.0))));
    let c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (1.0 / 40320.0))));
    let quadrant = i32(q) & 3;
    switch quadrant {
        case 0 { return vec2(s, c); }
        case 1 { return vec2(c, -s); }
        case 2 { return vec2(-s, -c); }
        default { return vec2(-c, s); }
    }
}
