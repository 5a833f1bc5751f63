// Shared WGSL: the source camera in f32, tagged by its model (`model`, MODEL_*). OCamCalib's
// fields come first; the other models read `lens` (src/gpu/uniforms.rs, `CameraParams::new`).
// Kernels that use it declare `var<uniform> cam: CameraParams;` and call `cam_world2cam` and
// `cam_cam2world`, which dispatch on the model.

struct CameraParams {
    centre: vec2<f32>,   // distortion centre (row, col)
    inv_det: f32,        // 1 / (c - d e)
    c: f32,
    d: f32,
    e: f32,
    n_ss: u32,
    n_invpol: u32,
    rho_scale: f32,      // ss is stored in t = rho / rho_scale; also the lens domain radius
    max_off_axis: f32,   // the largest off-axis angle the lens sees (radians)
    invpol_scale: f32,   // 2 / phi_max: x = phi * invpol_scale - 1, phi the off-axis angle
    model: u32,          // MODEL_*
    ss: array<vec4<f32>, 16>,      // ss[k] rho_scale^k
    invpol: array<vec4<f32>, 16>,  // invpol as Chebyshev coefficients c_k of T_k(x)
    // Models other than OCamCalib: lens[0] = (fx, fy, cx, cy), lens[1] = (skew,
    // max_off_axis, max_m_radius, cos max_off_axis), lens[2..12] the model's own parameters and derived
    // constants (computed in f64: src/gpu/uniforms.rs; the layout heads each
    // shaders/models/*.wgsl).
    lens: array<vec4<f32>, 12>,
}

const MODEL_OCAMCALIB: u32 = 0u;
const MODEL_KB4: u32 = 1u;
const MODEL_RADTAN: u32 = 2u;
const MODEL_MEI: u32 = 3u;
const MODEL_UCM: u32 = 4u;
const MODEL_EUCM: u32 = 5u;
const MODEL_DS: u32 = 6u;
const MODEL_FOV: u32 = 7u;

const HALF_PI: f32 = 1.5707963267948966;
const PI: f32 = 3.141592653589793;
const TAN_PI_8: f32 = 0.41421356237309503;
const QUARTER_PI: f32 = 0.7853981633974483;

// atan(u) for |u| <= tan(pi/8): its Taylor series to u^21 (truncation < 5e-10, far below f32),
// by Horner in u^2, so results do not depend on the driver's atan (WGSL allows 4096 ulp).
fn atan_small(u: f32) -> f32 {
    let u2 = u * u;
    var p = 1.0 / 21.0;
    p = p * u2 - 1.0 / 19.0;
    p = p * u2 + 1.0 / 17.0;
    p = p * u2 - 1.0 / 15.0;
    p = p * u2 + 1.0 / 13.0;
    p = p * u2 - 1.0 / 11.0;
    p = p * u2 + 1.0 / 9.0;
    p = p * u2 - 1.0 / 7.0;
    p = p * u2 + 1.0 / 5.0;
    p = p * u2 - 1.0 / 3.0;
    return u + u * u2 * p;
}

// atan2(y, x) to about 1 ulp with portable arithmetic only.
fn atan2_accurate(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let hi = max(ax, ay);
    if hi == 0.0 {
        return 0.0;
    }
    let t = min(ax, ay) / hi; // in [0, 1]
    var r: f32;
    if t > TAN_PI_8 {
        r = QUARTER_PI + atan_small((t - 1.0) / (t + 1.0));
    } else {
        r = atan_small(t);
    }
    if ay > ax {
        r = HALF_PI - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    return select(r, -r, y < 0.0);
}

fn ocam_ss_coeff(k: u32) -> f32 {
    return cam.ss[k / 4u][k % 4u];
}

fn ocam_invpol_coeff(k: u32) -> f32 {
    return cam.invpol[k / 4u][k % 4u];
}

// ss in the scaled variable t = rho / rho_scale, with its derivative d ss / d t.
fn ocam_ss_t(t: f32) -> vec2<f32> {
    var v = 0.0;
    var dv = 0.0;
    for (var k = cam.n_ss; k > 0u; k--) {
        dv = dv * t + v;
        v = v * t + ocam_ss_coeff(k - 1u);
    }
    return vec2(v, dv);
}

// ss(rho).
fn ocam_ss(rho: f32) -> f32 {
    return ocam_ss_t(rho / cam.rho_scale).x;
}

// Pixel (row, col) -> unit ray in the OCamCalib camera frame (x down, y right, axis -z).
fn ocam_cam2world(row: f32, col: f32) -> vec3<f32> {
    let dr = row - cam.centre.x;
    let dc = col - cam.centre.y;
    let u = cam.inv_det * (dr - cam.d * dc);
    let v = cam.inv_det * (-cam.e * dr + cam.c * dc);
    let w = ocam_ss(length(vec2(u, v)));
    return normalize(vec3(u, v, w));
}

// Sensor-plane (u, v) -> pixel (row, col).
fn ocam_affine(uv: vec2<f32>) -> vec2<f32> {
    return vec2(uv.x * cam.c + uv.y * cam.d + cam.centre.x, uv.x * cam.e + uv.y + cam.centre.y);
}

// The toolbox's world2cam (invpol) for a ray p (any scale): rho(theta) with theta =
// atan(z / n), evaluated as its Chebyshev series in the off-axis angle phi = atan2(n, -z)
// (= theta + pi/2, accurate near the axis) by Clenshaw's recurrence, which stays well
// conditioned in f32 however large and alternating the toolbox's coefficients are (the
// series is computed once in f64: src/camera/chebyshev.rs). Returns the sensor radius rho.
fn ocam_invpol_rho(n: f32, z: f32) -> f32 {
    let x = atan2_accurate(n, -z) * cam.invpol_scale - 1.0;
    let x2 = x + x;
    var b1 = 0.0;
    var b2 = 0.0;
    for (var k = cam.n_invpol - 1u; k > 0u; k--) {
        let b = x2 * b1 - b2 + ocam_invpol_coeff(k);
        b2 = b1;
        b1 = b;
    }
    return x * b1 - b2 + ocam_invpol_coeff(0u);
}

// Ray -> pixel (row, col) by invpol; the z axis maps to the centre.
fn ocam_world2cam(p: vec3<f32>) -> vec2<f32> {
    let n = length(p.xy);
    if n == 0.0 {
        return cam.centre;
    }
    return ocam_affine(p.xy * (ocam_invpol_rho(n, p.z) / n));
}

// The exact inverse: Newton steps on g(t) = n ss(t) - z rho_scale t (t = rho / rho_scale) from
// the invpol guess. Returns (row, col, 1), or (0, 0, 0) where the lens cannot see the ray.
fn ocam_world2cam_exact(p_in: vec3<f32>, steps: u32) -> vec3<f32> {
    let p = normalize(p_in);
    let n = length(p.xy);
    let off_axis = atan2_accurate(n, -p.z);
    if off_axis > cam.max_off_axis || (n == 0.0 && p.z >= 0.0) {
        return vec3(0.0);
    }
    if n == 0.0 {
        return vec3(cam.centre, 1.0);
    }
    let zs = p.z * cam.rho_scale;
    var t = clamp(ocam_invpol_rho(n, p.z) / cam.rho_scale, 0.0, 1.0);
    for (var i = 0u; i < steps; i++) {
        let s = ocam_ss_t(t);
        let g = n * s.x - zs * t;
        let dg = n * s.y - zs;
        if dg != 0.0 {
            t = clamp(t - g / dg, 0.0, 1.0);
        }
    }
    return vec3(ocam_affine(p.xy * (t * cam.rho_scale / n)), 1.0);
}

// The models other than OCamCalib (shaders/models/*.wgsl) speak OpenCV's conventions: axes x
// right, y down, z forward, pixels (u, v) = (col, row).

// Normalised (distorted) image point m -> pixel (u, v): u = fx mx + skew my + cx, v = fy my + cy.
fn cam_pixel_cv(m: vec2<f32>) -> vec2<f32> {
    let k = cam.lens[0];
    return vec2(k.x * m.x + cam.lens[1].x * m.y + k.z, k.y * m.y + k.w);
}

// Pixel (u, v) -> normalised (distorted) image point m (the inverse of `cam_pixel_cv`).
fn cam_normalised_cv(uv: vec2<f32>) -> vec2<f32> {
    let k = cam.lens[0];
    let my = (uv.y - k.w) / k.y;
    return vec2((uv.x - k.z - cam.lens[1].x * my) / k.x, my);
}

// A model's projection of a ray in library axes: (row, col, 1), or 0 where it has no pixel.
fn cam_project_lens(p: vec3<f32>) -> vec3<f32> {
    let len = length(p);
    if !(len > 0.0) || len > 3.0e38 {
        return vec3(0.0);
    }
    let q = p / len;
    let cv = vec3(q.y, q.x, -q.z);
    var r: vec3<f32>;
    switch cam.model {
        case MODEL_KB4 { r = kb4_project(cv); }
        case MODEL_RADTAN { r = radtan_project(cv); }
        case MODEL_MEI { r = mei_project(cv); }
        case MODEL_UCM { r = ucm_project(cv); }
        case MODEL_EUCM { r = eucm_project(cv); }
        case MODEL_DS { r = ds_project(cv); }
        default { r = fov_project(cv); }
    }
    if r.z == 0.0 {
        return vec3(0.0);
    }
    return vec3(r.y, r.x, 1.0);
}

// A model's unprojection of pixel (row, col): (unit ray in library axes, 1), or 0.
fn cam_unproject_lens(row: f32, col: f32) -> vec4<f32> {
    let uv = vec2(col, row);
    var r: vec4<f32>;
    switch cam.model {
        case MODEL_KB4 { r = kb4_unproject(uv); }
        case MODEL_RADTAN { r = radtan_unproject(uv); }
        case MODEL_MEI { r = mei_unproject(uv); }
        case MODEL_UCM { r = ucm_unproject(uv); }
        case MODEL_EUCM { r = eucm_unproject(uv); }
        case MODEL_DS { r = ds_unproject(uv); }
        default { r = fov_unproject(uv); }
    }
    if r.w == 0.0 {
        return vec4(0.0);
    }
    return vec4(r.y, r.x, -r.z, 1.0);
}

// Ray p (library axes, any scale) -> (row, col, 1), or (0, 0, 0) where the camera cannot see
// it; for OCamCalib `method` 1 is the exact inverse with `steps` Newton steps, 0 its invpol
// (the other models have one projection).
fn cam_world2cam(p: vec3<f32>, method: u32, steps: u32) -> vec3<f32> {
    switch cam.model {
        case MODEL_OCAMCALIB {
            if method == 1u {
                return ocam_world2cam_exact(p, steps);
            }
            return vec3(ocam_world2cam(p), 1.0);
        }
        default {
            return cam_project_lens(p);
        }
    }
}

// Pixel (row, col) -> (unit ray in library axes, 1), or (0, 0, 0, 0) where the model has no
// ray (OCamCalib has one everywhere).
fn cam_cam2world(row: f32, col: f32) -> vec4<f32> {
    switch cam.model {
        case MODEL_OCAMCALIB {
            return vec4(ocam_cam2world(row, col), 1.0);
        }
        default {
            return cam_unproject_lens(row, col);
        }
    }
}
