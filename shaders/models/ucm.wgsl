// The unified camera model, basalt's alpha form (src/camera/ucm.rs), OpenCV axes and pixels.
// lens[2] = (alpha, xi = alpha / (1 - alpha), w, r2_max): w = alpha / (1 - alpha) for alpha <=
// 0.5, else (1 - alpha) / alpha; r2_max = (1 - alpha)^2 / (2 alpha - 1) for alpha > 0.5 (the
// square root's domain, on the (1 - alpha)-scaled m), else f32 MAX.

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 where z <= -w |P|.
fn ucm_project(p: vec3<f32>) -> vec3<f32> {
    let q = cam.lens[2];
    if !(p.z > -q.z) {
        return vec3(0.0);
    }
    let den = q.x + (1.0 - q.x) * p.z; // alpha |p| + (1 - alpha) z, |p| = 1
    return vec3(cam_pixel_cv(p.xy / den), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 beyond r2_max.
fn ucm_unproject(uv: vec2<f32>) -> vec4<f32> {
    let q = cam.lens[2];
    let m = cam_normalised_cv(uv) * (1.0 - q.x);
    let r2 = dot(m, m);
    if !(r2 <= q.w) {
        return vec4(0.0);
    }
    let xi = q.y;
    let k = (xi + sqrt(max(1.0 + (1.0 - xi * xi) * r2, 0.0))) / (1.0 + r2);
    return vec4(normalize(vec3(k * m, k - xi)), 1.0);
}
