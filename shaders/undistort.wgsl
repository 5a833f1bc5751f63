// Fused undistortion: the view's mapping computed per output pixel and sampled in the same
// pass, with no LUT in memory (for views whose extrinsics change every frame).

@group(0) @binding(0) var<uniform> sp: SampleParams;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;
@group(0) @binding(3) var<uniform> cam: CameraParams;
@group(0) @binding(4) var<uniform> view: ViewParams;

fn source_coord(x: u32, y: u32) -> vec2<f32> {
    return view_source(x, y);
}

fn sample_pixel(x: u32, y: u32) -> Sample {
    return sample_at(source_coord(x, y));
}

@compute @workgroup_size(16, 16)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    remap_group(gid.xy);
}
