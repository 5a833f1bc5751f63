// Remap: output pixel (x, y) samples the source at its LUT entry (col, row), through
// common/sample.wgsl. f64 twin: src/cpu/remap.rs.

@group(0) @binding(0) var<uniform> sp: SampleParams;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;
// The LUT rows of this tile: (col, row) per output pixel, (local row * width + x).
@group(0) @binding(3) var<storage, read> lut: array<vec2<f32>>;

fn source_coord(x: u32, y: u32) -> vec2<f32> {
    return lut[(y - sp.dst_row0) * sp.dst_width + x];
}

fn sample_pixel(x: u32, y: u32) -> Sample {
    return sample_at(source_coord(x, y));
}

@compute @workgroup_size(16, 16)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    remap_group(gid.xy);
}
