// The double sphere model (src/camera/ds.rs), OpenCV axes and pixels.
// lens[2] = (xi, alpha, 2 alpha - 1, 0).

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 where z <= cos(max_off_axis) (lens[1].w:
// the f64 model's bound, src/camera/ds.rs).
fn ds_project(p: vec3<f32>) -> vec3<f32> {
    let q = cam.lens[2];
    if !(p.z > cam.lens[1].w) {
        return vec3(0.0);
    }
    let k = q.x + p.z; // xi |p| + z
    let d2 = sqrt(dot(p.xy, p.xy) + k * k);
    let den = q.y * d2 + (1.0 - q.y) * k;
    return vec3(cam_pixel_cv(p.xy / den), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where 1 - (2 alpha - 1) r^2 is not positive.
fn ds_unproject(uv: vec2<f32>) -> vec4<f32> {
    let q = cam.lens[2];
    let m = cam_normalised_cv(uv);
    let r2 = dot(m, m);
    let disc = 1.0 - q.z * r2;
    if !(disc > 0.0) {
        return vec4(0.0);
    }
    let xi = q.x;
    let a = q.y;
    let mz = (1.0 - a * a * r2) / (a * sqrt(disc) + 1.0 - a);
    let k = (mz * xi + sqrt(max(mz * mz + (1.0 - xi * xi) * r2, 0.0))) / (mz * mz + r2);
    return vec4(normalize(vec3(k * m, k * mz - xi)), 1.0);
}
