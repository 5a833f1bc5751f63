// Mei's unified omnidirectional model (src/camera/mei.rs), OpenCV axes and pixels:
// Xs = P / |P|, xu = Xs.xy / (Xs.z + xi), then radtan k1 k2 p1 p2 (radtan.wgsl's
// `radtan_distort`, lens[2] = (k1, k2, p1, p2), lens[3] = lens[4] = 0), then K with skew.
// lens[5] = (xi, 0, r2_lift (1 / (xi^2 - 1) for xi > 1, else f32 MAX),
// r2_und (the largest squared radius of xu inside the validity region)).

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 where z <= cos(theta_max) |P|
// (lens[1].w; theta_max: the lift's bound z > -min(xi, 1 / xi) |P|, or less where radtan
// stops being invertible: src/camera/mei.rs).
fn mei_project(p: vec3<f32>) -> vec3<f32> {
    let q = cam.lens[5];
    if !(p.z > cam.lens[1].w) {
        return vec3(0.0);
    }
    let xu = p.xy / (p.z + q.x);
    return vec3(cam_pixel_cv(radtan_distort(xu).m), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where no xu inside r2_und gives the pixel (r2_und is
// within the lift's domain r2_lift).
fn mei_unproject(uv: vec2<f32>) -> vec4<f32> {
    let q = cam.lens[5];
    let pu = radtan_undistort(cam_normalised_cv(uv), q.w);
    if pu.z == 0.0 {
        return vec4(0.0);
    }
    let xi = q.x;
    let r2 = dot(pu.xy, pu.xy);
    let s = sqrt(max(1.0 + (1.0 - xi * xi) * min(r2, q.z), 0.0));
    return vec4(normalize(vec3(pu.xy, 1.0 - xi * (r2 + 1.0) / (xi + s))), 1.0);
}
