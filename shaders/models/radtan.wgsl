// OpenCV's pinhole radial-tangential model with up to 14 coefficients (src/camera/radtan.rs),
// OpenCV axes and pixels. lens[2] = (k1, k2, p1, p2), lens[3] = (k3, k4, k5, k6),
// lens[4] = (s1, s2, s3, s4) (zero where the vector is shorter), lens[5..8] the rows of the
// tilt homography (identity without tau), lens[8..11] the rows of its inverse, lens[11].x =
// tan^2(theta_max) (the largest squared radius of the undistorted pinhole point; f32 MAX when
// theta_max >= 90 degrees), lens[1].y = theta_max. Mei (mei.wgsl) reuses `radtan_distort`
// with lens[3] = lens[4] = 0.

// 2-D Newton steps of the undistortion from the distorted point itself, kept inside r2_max.
// The radial map is increasing up to theta_max (the model's validity region), so the
// iteration converges there; each step squares the error once close, and the result is
// checked afterwards (residual and region). Measured on the lenses of src/gpu/models_tests.rs
// (lavapipe, radtan with 5/8/14 coefficients and Mei): 5 steps leave 5e-6 rad at an image
// corner, 10 give the same errors as 30 (f32 rounding only).
const RADTAN_NEWTON_STEPS: u32 = 10u;

// The relative residual |distort(p) - m| / max(|m|, 1) below which the undistortion counts as
// converged: a few f32 roundings of the distortion's terms (6e-8 each), and small enough that
// a pixel beyond the largest distorted radius (where Newton stops at r2_max) is rejected
// within ~1e-6 |m| fx px (< 1e-3 px) of the model's edge.
const RADTAN_RESIDUAL_TOL: f32 = 1e-6;

// The distorted point of the undistorted pinhole point p, and its Jacobian (columns d/dx,
// d/dy), before the tilt.
struct RadtanDistorted {
    m: vec2<f32>,
    jac: mat2x2<f32>,
}

fn radtan_distort(p: vec2<f32>) -> RadtanDistorted {
    let k = cam.lens[2]; // k1 k2 p1 p2
    let kk = cam.lens[3]; // k3 k4 k5 k6
    let s = cam.lens[4]; // s1 s2 s3 s4
    let x = p.x;
    let y = p.y;
    let r2 = x * x + y * y;
    let num = 1.0 + r2 * (k.x + r2 * (k.y + r2 * kk.x));
    let den = 1.0 + r2 * (kk.y + r2 * (kk.z + r2 * kk.w));
    let dnum = k.x + r2 * (2.0 * k.y + r2 * 3.0 * kk.x);
    let dden = kk.y + r2 * (2.0 * kk.z + r2 * 3.0 * kk.w);
    let rad = num / den;
    let drad = (dnum * den - num * dden) / (den * den); // d rad / d r2
    let xy2 = 2.0 * x * y;
    let mx = x * rad + k.z * xy2 + k.w * (r2 + 2.0 * x * x) + r2 * (s.x + r2 * s.y);
    let my = y * rad + k.z * (r2 + 2.0 * y * y) + k.w * xy2 + r2 * (s.z + r2 * s.w);
    let sx = 2.0 * (s.x + 2.0 * s.y * r2);
    let sy = 2.0 * (s.z + 2.0 * s.w * r2);
    let cross = xy2 * drad + 2.0 * k.z * x + 2.0 * k.w * y;
    let dxdx = rad + 2.0 * x * x * drad + 2.0 * k.z * y + 6.0 * k.w * x + x * sx;
    let dxdy = cross + y * sx;
    let dydx = cross + x * sy;
    let dydy = rad + 2.0 * y * y * drad + 6.0 * k.z * y + 2.0 * k.w * x + y * sy;
    return RadtanDistorted(vec2(mx, my), mat2x2(vec2(dxdx, dydx), vec2(dxdy, dydy)));
}

// Solves radtan_distort(p) = m by Newton from p = m: (p, 1), or (0, 0) when the result does
// not lie inside r2_max or does not reproduce m.
fn radtan_undistort(m: vec2<f32>, r2_max: f32) -> vec3<f32> {
    var p = m;
    for (var i = 0u; i < RADTAN_NEWTON_STEPS; i++) {
        let d = radtan_distort(p);
        let det = determinant(d.jac);
        if det == 0.0 {
            break;
        }
        let e = d.m - m;
        let j = d.jac;
        p = p - vec2(j[1].y * e.x - j[1].x * e.y, -j[0].y * e.x + j[0].x * e.y) / det;
        // Stay inside the region where the map is invertible.
        let r2 = dot(p, p);
        if r2 > r2_max {
            p = p * sqrt(r2_max / r2);
        }
    }
    let res = length(radtan_distort(p).m - m);
    if !(dot(p, p) < r2_max && res <= RADTAN_RESIDUAL_TOL * max(length(m), 1.0)) {
        return vec3(0.0);
    }
    return vec3(p, 1.0);
}

// The tilt homography (rows lens[base..base + 3]) applied to (m, 1): (m', 1), or 0 where the
// point maps behind (w <= 0; never without tilt, whose rows are the identity's).
fn radtan_homography(m: vec2<f32>, base: u32) -> vec3<f32> {
    let h = vec3(m, 1.0);
    let w = vec3(
        dot(cam.lens[base].xyz, h),
        dot(cam.lens[base + 1u].xyz, h),
        dot(cam.lens[base + 2u].xyz, h),
    );
    if !(w.z > 0.0) {
        return vec3(0.0);
    }
    return vec3(w.xy / w.z, 1.0);
}

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 behind the camera or where the pinhole
// radius reaches tan(theta_max).
fn radtan_project(p: vec3<f32>) -> vec3<f32> {
    if !(p.z > 0.0) {
        return vec3(0.0);
    }
    let x = p.xy / p.z;
    if !(dot(x, x) < cam.lens[11].x) {
        return vec3(0.0);
    }
    let m = radtan_homography(radtan_distort(x).m, 5u);
    if m.z == 0.0 {
        return vec3(0.0);
    }
    return vec3(cam_pixel_cv(m.xy), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where no ray within theta_max gives the pixel.
fn radtan_unproject(uv: vec2<f32>) -> vec4<f32> {
    let m = radtan_homography(cam_normalised_cv(uv), 8u);
    if m.z == 0.0 {
        return vec4(0.0);
    }
    let p = radtan_undistort(m.xy, cam.lens[11].x);
    if p.z == 0.0 {
        return vec4(0.0);
    }
    return vec4(normalize(vec3(p.xy, 1.0)), 1.0);
}
