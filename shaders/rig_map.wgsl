// Rig camera map: for every output pixel of a rig surface (bird's-eye ground plane, surround
// sphere or cylinder), the vehicle-frame point moved into one camera by P_C = R P_V + t, its
// fisheye (col, row) and blend weight. f64 twin: src/cpu/rig.rs.

@group(0) @binding(0) var<uniform> cam: CameraParams;
@group(0) @binding(1) var<uniform> rig: RigParams;
@group(0) @binding(2) var<storage, read_write> out_map: array<vec4<f32>>;

@compute @workgroup_size(16, 16)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= rig.width || gid.y >= rig.rows {
        return;
    }
    out_map[gid.y * rig.width + gid.x] = rig_source(gid.x, gid.y + rig.row0);
}
