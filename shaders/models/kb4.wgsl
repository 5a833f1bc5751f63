// Kannala-Brandt k1..k4 in basalt's atan2 form (src/camera/kb4.rs), OpenCV axes and pixels.
// lens[2] = (k1, k2, k3, k4); theta_max = lens[1].y (the first root of d'(theta), or pi),
// d_max = lens[1].z = d(theta_max).

// Newton steps of the unprojection. Bracketed on [0, theta_max], where d is increasing: a
// step that leaves the bracket bisects it instead, so it cannot diverge. From theta =
// min(|m|, theta_max) Newton converges quadratically once close; the slow part is the start
// far from the root (a 360° lens near theta = pi) and next to a double root at theta_max
// (d' = 0), where f32 cannot resolve theta better than sqrt(eps) anyway. Measured on the
// lenses of src/gpu/models_tests.rs (lavapipe): 6 steps leave 2e-3 rad near theta = pi, 9 give
// the same errors as 12 and 40 (f32 rounding only); 12 keeps a margin.
const KB4_NEWTON_STEPS: u32 = 12u;

// (d(theta), d'(theta)).
fn kb4_d(t: f32) -> vec2<f32> {
    let k = cam.lens[2];
    let t2 = t * t;
    let p = 1.0 + t2 * (k.x + t2 * (k.y + t2 * (k.z + t2 * k.w)));
    let dp = 1.0 + t2 * (3.0 * k.x + t2 * (5.0 * k.y + t2 * (7.0 * k.z + t2 * 9.0 * k.w)));
    return vec2(t * p, dp);
}

// Point (OpenCV axes, unit length) -> (u, v, 1), or 0 where the model has no pixel.
fn kb4_project(p: vec3<f32>) -> vec3<f32> {
    let r = length(p.xy);
    let theta = atan2_accurate(r, p.z);
    if theta > cam.lens[1].y {
        return vec3(0.0);
    }
    if r == 0.0 {
        // On the axis: the principal point in front, nothing behind (theta_max = pi).
        return select(vec3(0.0), vec3(cam.lens[0].zw, 1.0), p.z > 0.0);
    }
    let m = p.xy * (kb4_d(theta).x / r);
    return vec3(cam_pixel_cv(m), 1.0);
}

// Pixel (u, v) -> (unit ray, 1), or 0 where |m| > d_max.
fn kb4_unproject(uv: vec2<f32>) -> vec4<f32> {
    let m = cam_normalised_cv(uv);
    let td = length(m);
    if !(td <= cam.lens[1].z) {
        return vec4(0.0);
    }
    if td == 0.0 {
        return vec4(0.0, 0.0, 1.0, 1.0);
    }
    var lo = 0.0;
    var hi = cam.lens[1].y;
    var t = min(td, hi);
    for (var i = 0u; i < KB4_NEWTON_STEPS; i++) {
        let d = kb4_d(t);
        let f = d.x - td;
        if f == 0.0 {
            break;
        }
        if f > 0.0 {
            hi = t;
        } else {
            lo = t;
        }
        var tn = t - f / d.y;
        if !(tn > lo && tn < hi) {
            tn = 0.5 * (lo + hi);
        }
        t = tn;
    }
    let sc = sincos_accurate(t);
    return vec4(m * (sc.x / td), sc.y, 1.0);
}
