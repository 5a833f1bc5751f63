// Shared WGSL: output views as data. Kernels that use it declare
// `var<uniform> view: ViewParams;` (and `cam: OcamParams` for view_source).

struct ViewParams {
    rotation: mat3x3<f32>,  // virtual camera frame -> fisheye frame
    kind: u32,              // 0 = perspective (pinhole K)
    width: u32,
    rows: u32,              // output rows in this tile
    row0: u32,              // first output row of this tile
    method: u32,            // 0 = invpol, 1 = exact
    newton_steps: u32,
    _pad0: u32,
    _pad1: u32,
    k: vec4<f32>,           // perspective: fx, fy, cx, cy
    k2: vec4<f32>,          // perspective: skew
}

// The ray of output pixel (col x, row y) in the fisheye frame (any scale).
fn view_ray(x: u32, y: u32) -> vec3<f32> {
    let col = f32(x);
    let row = f32(y);
    // Pinhole in OpenCV axes, then (x, y, z)_cv = (y, x, -z)_ocam.
    let ycv = (row - view.k.w) / view.k.y;
    let xcv = (col - view.k.z - view.k2.x * ycv) / view.k.x;
    return view.rotation * vec3(ycv, xcv, -1.0);
}

// The fisheye pixel (col, row) = (mapx, mapy) that output pixel (x, y) shows.
fn view_source(x: u32, y: u32) -> vec2<f32> {
    let ray = view_ray(x, y);
    if view.method == 1u {
        let r = ocam_world2cam_exact(ray, view.newton_steps);
        if r.z == 0.0 {
            return vec2(NO_SOURCE);
        }
        return r.yx;
    }
    return ocam_world2cam(ray).yx;
}
