// The extended unified camera model (src/camera/eucm.rs), OpenCV axes and pixels.
// lens[2] = (alpha, beta, w, r2_max): w as in UCM; r2_max = 1 / (beta (2 alpha - 1)) for
// alpha > 0.5 (exclusive), else f32 MAX.

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 where z <= -w rho.
fn eucm_project(p: vec3<f32>) -> vec3<f32> {
    let q = cam.lens[2];
    let rho = sqrt(q.y * dot(p.xy, p.xy) + p.z * p.z);
    if !(p.z > -q.z * rho) {
        return vec3(0.0);
    }
    let den = q.x * rho + (1.0 - q.x) * p.z;
    return vec3(cam_pixel_cv(p.xy / den), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where r^2 >= r2_max.
fn eucm_unproject(uv: vec2<f32>) -> vec4<f32> {
    let q = cam.lens[2];
    let m = cam_normalised_cv(uv);
    let r2 = dot(m, m);
    if !(r2 < q.w) {
        return vec4(0.0);
    }
    let a = q.x;
    let b = q.y;
    let mz = (1.0 - b * a * a * r2) / (a * sqrt(max(1.0 - (2.0 * a - 1.0) * b * r2, 0.0)) + (1.0 - a));
    return vec4(normalize(vec3(m, mz)), 1.0);
}
