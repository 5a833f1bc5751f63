// The FOV model in basalt's atan2 form (src/camera/fov.rs), OpenCV axes and pixels.
// lens[2] = (w, 2 tan(w / 2), 0, 0); lens[1].z = max_m_radius (pi / w or less).

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 beyond theta_max (lens[1].y).
fn fov_project(p: vec3<f32>) -> vec3<f32> {
    let q = cam.lens[2];
    let r = length(p.xy);
    if atan2_accurate(r, p.z) > cam.lens[1].y {
        return vec3(0.0);
    }
    if r == 0.0 {
        // On the axis: the principal point in front, nothing behind.
        return select(vec3(0.0), vec3(cam.lens[0].zw, 1.0), p.z > 0.0);
    }
    let rd = atan2_accurate(q.y * r, p.z) / q.x;
    return vec3(cam_pixel_cv(p.xy * (rd / r)), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where |m| >= max_m_radius (pi / w).
fn fov_unproject(uv: vec2<f32>) -> vec4<f32> {
    let q = cam.lens[2];
    let m = cam_normalised_cv(uv);
    let rd = length(m);
    if !(rd < cam.lens[1].z) {
        return vec4(0.0);
    }
    if rd == 0.0 {
        return vec4(0.0, 0.0, 1.0, 1.0);
    }
    let sc = sincos_accurate(rd * q.x);
    return vec4(normalize(vec3(m * (sc.x / (q.y * rd)), sc.y)), 1.0);
}
