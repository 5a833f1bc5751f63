// LUT generation: for every output pixel of a view, the fisheye (col, row) it shows.

@group(0) @binding(0) var<uniform> cam: CameraParams;
@group(0) @binding(1) var<uniform> view: ViewParams;
@group(0) @binding(2) var<storage, read_write> lut: array<vec2<f32>>;

@compute @workgroup_size(16, 16)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= view.width || gid.y >= view.rows {
        return;
    }
    lut[gid.y * view.width + gid.x] = view_source(gid.x, gid.y + view.row0);
}
