// Shared WGSL: output views as data. Kernels that use it declare
// `var<uniform> view: ViewParams;` and `var<uniform> cam: CameraParams;`; needs common/trig.wgsl.
// The camera view calls `tgt_cam_cam2world`: camera.wgsl's functions reading `view.target`
// instead of `cam`, generated when the kernel is composed (src/gpu/shaders.rs, `retarget`).

struct ViewParams {
    rotation: mat3x3<f32>,  // virtual camera frame -> fisheye frame (OCamCalib axes)
    kind: u32,              // VIEW_*
    width: u32,
    rows: u32,              // output rows in this tile
    row0: u32,              // first output row of this tile
    method: u32,            // 0 = invpol, 1 = exact
    newton_steps: u32,
    lon_j0: i32,            // equirect: first quarter turn of lon_ref
    lat_j0: i32,            // equirect: first quarter turn of lat_ref
    k: vec4<f32>,           // the kind's parameters (src/gpu/uniforms.rs, `view_kind`)
    k2: vec4<f32>,
    // Equirect: (hi, lo) pairs of the t where the angle a0 + t da is (j0 + i) pi/2
    // (src/gpu/uniforms.rs, `angle_refs`).
    lon_ref: array<vec4<f32>, 3>,
    lat_ref: array<vec4<f32>, 3>,
    target_cam: CameraParams,  // camera view: the target camera (zero for the other kinds)
}

const VIEW_PERSPECTIVE: u32 = 0u;   // k = (fx, fy, cx, cy), k2.x = skew
const VIEW_CYLINDRICAL: u32 = 1u;   // k = (fx, fy, cx, cy)
const VIEW_EQUIRECT: u32 = 2u;      // k = (lon_min, dlon, lat_max, dlat)
const VIEW_PANORAMIC: u32 = 3u;     // k = (rmin, rmax, height, 0)
const VIEW_CAMERA: u32 = 4u;        // the target camera in view.target

// (sin, cos) of r + j pi/2.
fn quarter_turns(sc: vec2<f32>, j: i32) -> vec2<f32> {
    switch j & 3 {
        case 0 { return sc; }
        case 1 { return vec2(sc.y, -sc.x); }
        case 2 { return -sc; }
        default { return vec2(-sc.y, sc.x); }
    }
}

// (sin, cos) of a0 + t da, reduced about its nearest quarter turn j pi/2 as
// ((t - hi) - lo) da, with (hi, lo) = pair i of the view's references (j = j0 + i): accurate
// relative to the distance from the quarter turn, so a ray near the back pole keeps its
// direction (a fisheye past 180° maps the pole to a circle).
fn reduced_sincos(t: f32, a0: f32, da: f32, j0: i32, pair: vec2<f32>, i: i32) -> vec2<f32> {
    let r = ((t - pair.x) - pair.y) * da;
    return quarter_turns(sincos_accurate(r), j0 + i);
}

fn equirect_lon(t: f32) -> vec2<f32> {
    let j = i32(round((view.k.x + t * view.k.y) / HALF_PI));
    let i = clamp(j - view.lon_j0, 0, 5);
    let v = view.lon_ref[i / 2];
    let pair = select(v.xy, v.zw, (i & 1) == 1);
    return reduced_sincos(t, view.k.x, view.k.y, view.lon_j0, pair, i);
}

fn equirect_lat(t: f32) -> vec2<f32> {
    let j = i32(round((view.k.z - t * view.k.w) / HALF_PI));
    let i = clamp(j - view.lat_j0, 0, 5);
    let v = view.lat_ref[i / 2];
    let pair = select(v.xy, v.zw, (i & 1) == 1);
    return reduced_sincos(t, view.k.z, -view.k.w, view.lat_j0, pair, i);
}

// The ray of output pixel (col x, row y) in the virtual camera's OpenCV axes.
fn view_ray_cv(x: u32, y: u32) -> vec3<f32> {
    let col = f32(x);
    let row = f32(y);
    switch view.kind {
        case VIEW_CYLINDRICAL {
            let sc = sincos_accurate((col - view.k.z) / view.k.x);
            return vec3(sc.x, (row - view.k.w) / view.k.y, sc.y);
        }
        case VIEW_EQUIRECT {
            let lon = equirect_lon(col + 0.5);
            let lat = equirect_lat(row + 0.5);
            return vec3(lat.y * lon.x, -lat.x, lat.y * lon.y);
        }
        default {
            let ycv = (row - view.k.w) / view.k.y;
            let xcv = (col - view.k.z - view.k2.x * ycv) / view.k.x;
            return vec3(xcv, ycv, 1.0);
        }
    }
}

// The ray of output pixel (x, y) in the fisheye frame (any scale).
fn view_ray(x: u32, y: u32) -> vec3<f32> {
    let cv = view_ray_cv(x, y);
    return view.rotation * vec3(cv.y, cv.x, -cv.z);
}

// The fisheye pixel (col, row) = (mapx, mapy) that output pixel (x, y) shows.
fn view_source(x: u32, y: u32) -> vec2<f32> {
    if view.kind == VIEW_PANORAMIC {
        // theta = -x / W 2 pi, reduced exactly in integers: 4x = q W + rem, so
        // theta = -(q pi/2 + r) with r = rem / W pi/2 in [0, pi/2).
        let q4 = 4u * x;
        let q = (q4 / view.width) & 3u;
        let sc_r = sincos_accurate(f32(q4 % view.width) / f32(view.width) * HALF_PI);
        var sc: vec2<f32>; // (sin, cos) of q pi/2 + r
        switch q {
            case 0u { sc = sc_r; }
            case 1u { sc = vec2(sc_r.y, -sc_r.x); }
            case 2u { sc = -sc_r; }
            default { sc = vec2(-sc_r.y, sc_r.x); }
        }
        let rho = view.k.y - (view.k.y - view.k.x) / view.k.z * f32(y);
        return vec2(cam.centre.y - rho * sc.x, cam.centre.x + rho * sc.y); // (col, row)
    }
    var ray: vec3<f32>;
    if view.kind == VIEW_CAMERA {
        // The target camera's ray of its pixel (row y, col x), library axes, then the turn.
        let t = tgt_cam_cam2world(f32(y), f32(x));
        if t.w == 0.0 {
            return vec2(NO_SOURCE);
        }
        ray = view.rotation * t.xyz;
    } else {
        ray = view_ray(x, y);
    }
    let r = cam_world2cam(ray, view.method, view.newton_steps);
    if r.z == 0.0 {
        return vec2(NO_SOURCE);
    }
    return r.yx;
}
