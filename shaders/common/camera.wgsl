// Shared WGSL: the OCamCalib model in f32. Kernels that use it declare
// `@group(0) @binding(0) var<uniform> cam: OcamParams;`.

struct OcamParams {
    centre: vec2<f32>,   // distortion centre (row, col)
    inv_det: f32,        // 1 / (c - d e)
    c: f32,
    d: f32,
    e: f32,
    n_ss: u32,
    n_invpol: u32,
    rho_scale: f32,      // ss is stored in t = rho / rho_scale
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
    ss: array<vec4<f32>, 16>,
    invpol: array<vec4<f32>, 16>,
}

fn ocam_ss_coeff(k: u32) -> f32 {
    return cam.ss[k / 4u][k % 4u];
}

// ss(rho) by Horner in the scaled variable t = rho / rho_scale.
fn ocam_ss(rho: f32) -> f32 {
    let t = rho / cam.rho_scale;
    var acc = 0.0;
    for (var k = cam.n_ss; k > 0u; k--) {
        acc = acc * t + ocam_ss_coeff(k - 1u);
    }
    return acc;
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
