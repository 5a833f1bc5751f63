// world2cam for a list of rays: (x, y, z) -> (row, col, visible, 0).

@group(0) @binding(0) var<uniform> cam: CameraParams;
@group(0) @binding(1) var<uniform> params: PointsParams;
@group(0) @binding(2) var<storage, read> rays: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> pixels: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= params.count {
        return;
    }
    pixels[gid.x] = vec4(cam_world2cam(rays[gid.x].xyz, params.method, params.newton_steps), 0.0);
}
