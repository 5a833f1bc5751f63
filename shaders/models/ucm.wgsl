// The unified camera model, basalt's alpha form (src/camera/ucm.rs), OpenCV axes and pixels.
// lens[2] = (alpha, 1 - 2 alpha, 0, 0). Like every sphere model (mei, eucm, ds), the rays it
// sees are those less than max_off_axis off the axis: z > cos(max_off_axis) |P| (lens[1].w;
// for UCM cos = -w, w = alpha / (1 - alpha) for alpha <= 0.5, else (1 - alpha) / alpha).

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 where z <= cos(max_off_axis).
fn ucm_project(p: vec3<f32>) -> vec3<f32> {
    let q = cam.lens[2];
    if !(p.z > cam.lens[1].w) {
        return vec3(0.0);
    }
    let den = q.x + (1.0 - q.x) * p.z; // alpha |p| + (1 - alpha) z, |p| = 1
    return vec3(cam_pixel_cv(p.xy / den), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where the discriminant 1 + (1 - 2 alpha) |m|^2 is not
// positive (only for alpha > 0.5: basalt's documented bound, not its code's looser one).
fn ucm_unproject(uv: vec2<f32>) -> vec4<f32> {
    let q = cam.lens[2];
    let m = cam_normalised_cv(uv);
    let s = dot(m, m);
    let disc = 1.0 + s * q.y;
    if !(disc > 0.0) {
        return vec4(0.0);
    }
    let a = q.x;
    let b = 1.0 - a;
    let z = (sqrt(disc) - s * a * b) / (1.0 + s * b * b);
    return vec4(normalize(vec3(m * (a + b * z), z)), 1.0);
}
