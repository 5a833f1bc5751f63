// Shared WGSL: rig output surfaces and one camera's view of them. Kernels that use it declare
// `var<uniform> rig: RigParams;` and `var<uniform> cam: CameraParams;`. f64 twin: src/rig/mod.rs
// (`OutputSurface::point`, `RigCamera::source`, `camera_weight`).

struct RigParams {
    rotation: mat3x3<f32>,    // vehicle -> camera (OCamCalib axes): P_C = R P_V + t
    translation: vec4<f32>,   // xyz = t (metres)
    kind: u32,                // SURFACE_*
    width: u32,
    rows: u32,                // output rows in this tile
    row0: u32,                // first output row of this tile
    method: u32,              // 0 = invpol, 1 = exact
    newton_steps: u32,
    src_width: u32,           // the camera's image size
    src_height: u32,
    k: vec4<f32>,             // the surface's parameters (src/gpu/uniforms.rs, `surface_kind`)
    k2: vec4<f32>,
    blend: vec4<f32>,         // (feather_px, angle_power, max_off_axis, 0)
}

const SURFACE_BIRDSEYE: u32 = 0u;     // k = (x_max, dx per row, y_max, dy per col), k2.x = z
const SURFACE_EQUIRECT: u32 = 1u;     // k = (lon_min, dlon, lat_max, dlat), k2 = (centre, radius)
const SURFACE_CYLINDRICAL: u32 = 2u;  // k = (lon_min, dlon, h_max, dh), k2 = (centre, radius)

// The vehicle-frame point that output pixel (col x, row y) shows.
fn rig_point(x: u32, y: u32) -> vec3<f32> {
    let col = f32(x) + 0.5;
    let row = f32(y) + 0.5;
    switch rig.kind {
        case SURFACE_BIRDSEYE {
            return vec3(rig.k.x - row * rig.k.y, rig.k.z - col * rig.k.w, rig.k2.x);
        }
        case SURFACE_EQUIRECT {
            let lon = sincos_accurate(rig.k.x + col * rig.k.y);
            let lat = sincos_accurate(rig.k.z - row * rig.k.w);
            return rig.k2.xyz + rig.k2.w * vec3(lat.y * lon.y, -lat.y * lon.x, lat.x);
        }
        default {
            let lon = sincos_accurate(rig.k.x + col * rig.k.y);
            return rig.k2.xyz + rig.k2.w * vec3(lon.y, -lon.x, rig.k.z - row * rig.k.w);
        }
    }
}

// 3t^2 - 2t^3 of t = x clamped to [0, 1].
fn smooth_ramp(x: f32) -> f32 {
    let t = clamp(x, 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// (col, row, weight, 0) of the camera pixel that shows output pixel (x, y); (NO_SOURCE,
// NO_SOURCE, 0, 0) where the camera does not see the point.
fn rig_source(x: u32, y: u32) -> vec4<f32> {
    let none = vec4(NO_SOURCE, NO_SOURCE, 0.0, 0.0);
    let p = rig.rotation * rig_point(x, y) + rig.translation.xyz;
    let off_axis = atan2_accurate(length(p.xy), -p.z);
    if !(off_axis < rig.blend.z) {
        return none;
    }
    let r = cam_world2cam(p, rig.method, rig.newton_steps);
    if r.z == 0.0 {
        return none;
    }
    let px = r.xy; // (row, col)
    let edge = min(
        min(px.x, f32(rig.src_height - 1u) - px.x),
        min(px.y, f32(rig.src_width - 1u) - px.y),
    );
    let angular = max(1.0 - off_axis / rig.blend.z, 0.0);
    let w = smooth_ramp(edge / rig.blend.x) * pow(angular, rig.blend.y);
    if !(w > 0.0) {
        return none;
    }
    return vec4(px.y, px.x, w, 0.0);
}
