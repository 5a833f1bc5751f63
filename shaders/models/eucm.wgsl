// The extended unified camera model (src/camera/eucm.rs), OpenCV axes and pixels.
// lens[2] = (alpha, beta, (2 alpha - 1) beta, 0).

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 where z <= cos(max_off_axis) (lens[1].w:
// the model's z > -w rho on the unit sphere, w as in UCM).
fn eucm_project(p: vec3<f32>) -> vec3<f32> {
    let q = cam.lens[2];
    if !(p.z > cam.lens[1].w) {
        return vec3(0.0);
    }
    let rho = sqrt(q.y * dot(p.xy, p.xy) + p.z * p.z);
    let den = q.x * rho + (1.0 - q.x) * p.z;
    return vec3(cam_pixel_cv(p.xy / den), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where 1 - (2 alpha - 1) beta r^2 is not positive.
fn eucm_unproject(uv: vec2<f32>) -> vec4<f32> {
    let q = cam.lens[2];
    let m = cam_normalised_cv(uv);
    let r2 = dot(m, m);
    let disc = 1.0 - q.z * r2;
    if !(disc > 0.0) {
        return vec4(0.0);
    }
    let a = q.x;
    let b = q.y;
    let mz = (1.0 - b * a * a * r2) / (a * sqrt(disc) + (1.0 - a));
    return vec4(normalize(vec3(m, mz)), 1.0);
}
