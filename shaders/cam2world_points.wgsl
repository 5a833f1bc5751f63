// cam2world for a list of pixels: (row, col) -> unit ray (x, y, z, 1), or (0, 0, 0, 0) where
// the model has no ray.

@group(0) @binding(0) var<uniform> cam: CameraParams;
@group(0) @binding(1) var<uniform> params: PointsParams;
@group(0) @binding(2) var<storage, read> pixels: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read_write> rays: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= params.count {
        return;
    }
    let p = pixels[gid.x];
    rays[gid.x] = cam_cam2world(p.x, p.y);
}
