// Unprojection map: the unit ray of every pixel of the fisheye image (cam2world), rotated into
// a target frame. Output: one vec4 per pixel (x, y, z, 1), row-major; (0, 0, 0, 0) where the
// model has no ray.

struct UnprojectParams {
    rotation: mat3x3<f32>,
    width: u32,
    rows: u32,
    row0: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> cam: CameraParams;
@group(0) @binding(1) var<uniform> params: UnprojectParams;
@group(0) @binding(2) var<storage, read_write> rays: array<vec4<f32>>;

@compute @workgroup_size(16, 16)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= params.width || gid.y >= params.rows {
        return;
    }
    let ray = cam_cam2world(f32(gid.y + params.row0), f32(gid.x));
    rays[gid.y * params.width + gid.x] = vec4(params.rotation * ray.xyz, ray.w);
}
