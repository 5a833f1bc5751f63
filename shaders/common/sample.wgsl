// Shared WGSL: sampling a source image stored as packed little-endian bytes in `array<u32>`
// (all six PixelFormats), border index mapping, nearest / bilinear / bicubic, and the encode +
// store of whole output words. f64 twin: src/cpu/sample.rs (the contract is documented there).
//
// A kernel that uses it declares, in its own file:
//   @group(0) @binding(0) var<uniform> sp: SampleParams;
//   @group(0) @binding(1) var<storage, read> src: array<u32>;         // source row window
//   @group(0) @binding(2) var<storage, read_write> dst: array<u32>;   // output tile, padded rows
//   fn source_coord(x: u32, y: u32) -> vec2<f32>  // (col, row), full-source pixels, for output
//                                                 // pixel x of global output row y
// and calls `remap_group(gid.xy)` from `@compute @workgroup_size(16, 16) fn main`. Its own
// bindings start at 3. Each invocation writes one group of horizontally adjacent output pixels
// that fills whole u32 words (`group_pixels()` pixels in `group_words()` words).

const FMT_GRAY8: u32 = 0u;
const FMT_RGB8: u32 = 1u;
const FMT_RGBA8: u32 = 2u;
const FMT_GRAY16: u32 = 3u;
const FMT_RGBA16: u32 = 4u;
const FMT_GRAYF32: u32 = 5u;

const INTERP_NEAREST: u32 = 0u;
const INTERP_BILINEAR: u32 = 1u;
const INTERP_BICUBIC: u32 = 2u;
// Area (shaders/remap_area.wgsl) samples its bilinear part with INTERP = INTERP_BILINEAR.
const INTERP_AREA: u32 = 3u;

const BORDER_CONSTANT: u32 = 0u;
const BORDER_REPLICATE: u32 = 1u;
const BORDER_REFLECT: u32 = 2u;
const BORDER_TRANSPARENT: u32 = 3u;

// The job's pixel format, interpolation and border: pipeline-overridable constants, so each
// combination compiles to straight-line code (SampleParams carries the same codes for reference).
override FORMAT: u32 = FMT_RGBA8;
override INTERP: u32 = INTERP_BILINEAR;
override BORDER: u32 = BORDER_CONSTANT;

// Coordinates are clamped to +-2^24 (`COORD_LIMIT` in src/cpu/sample.rs).
const COORD_LIMIT: f32 = 16777216.0;
// OpenCV's bicubic parameter.
const CUBIC_A: f32 = -0.75;

struct SampleParams {
    fill: vec4<f32>,      // Constant border value per channel, format units
    src_width: u32,       // full source size
    src_height: u32,
    src_row0: u32,        // first source row in `src` (the window)
    src_rows: u32,        // rows in the window (0: none)
    src_stride: u32,      // bytes per source row
    dst_width: u32,       // output width (pixels)
    dst_rows: u32,        // output rows in this tile
    dst_row0: u32,        // first output row of this tile
    dst_row_words: u32,   // u32 words per padded output row in `dst`
    format: u32,          // FMT_*
    interp: u32,          // INTERP_*
    border: u32,          // BORDER_*
}

// Output pixels per invocation: enough to fill whole words.
fn group_pixels() -> u32 {
    switch FORMAT {
        case FMT_GRAY8, FMT_RGB8 { return 4u; }
        case FMT_GRAY16 { return 2u; }
        default { return 1u; }
    }
}

// Words written per invocation.
fn group_words() -> u32 {
    switch FORMAT {
        case FMT_RGB8 { return 3u; }
        case FMT_RGBA16 { return 2u; }
        default { return 1u; }
    }
}

fn src_byte(o: u32) -> u32 {
    return (src[o >> 2u] >> ((o & 3u) * 8u)) & 0xffu;
}

fn src_half(o: u32) -> u32 {
    return (src[o >> 2u] >> ((o & 2u) * 8u)) & 0xffffu;
}

// Every channel of source pixel `x` in window row `wy`, format units.
fn load_pixel(x: u32, wy: u32) -> vec4<f32> {
    let row = wy * sp.src_stride;
    switch FORMAT {
        case FMT_GRAY8 {
            return vec4(f32(src_byte(row + x)), 0.0, 0.0, 0.0);
        }
        case FMT_RGB8 {
            let o = row + 3u * x;
            return vec4(f32(src_byte(o)), f32(src_byte(o + 1u)), f32(src_byte(o + 2u)), 0.0);
        }
        case FMT_RGBA8 {
            let w = src[(row + 4u * x) >> 2u];
            return vec4<f32>(vec4(w & 0xffu, (w >> 8u) & 0xffu, (w >> 16u) & 0xffu, w >> 24u));
        }
        case FMT_GRAY16 {
            return vec4(f32(src_half(row + 2u * x)), 0.0, 0.0, 0.0);
        }
        case FMT_RGBA16 {
            let i = (row + 8u * x) >> 2u;
            let a = src[i];
            let b = src[i + 1u];
            return vec4<f32>(vec4(a & 0xffffu, a >> 16u, b & 0xffffu, b >> 16u));
        }
        default {
            return vec4(bitcast<f32>(src[(row + 4u * x) >> 2u]), 0.0, 0.0, 0.0);
        }
    }
}

// OpenCV BORDER_REFLECT (cba|abcd|dcb) of `i` into 0..n, repeated for any distance.
fn reflect_index(i: i32, n: i32) -> i32 {
    if n <= 1 {
        return 0;
    }
    let period = 2 * n;
    var m = i % period;
    if m < 0 {
        m += period;
    }
    return select(m, period - 1 - m, m >= n);
}

// `i` mapped into 0..n by the border mode; -1 reads the fill value.
fn border_index(i: i32, n: i32) -> i32 {
    switch BORDER {
        case BORDER_CONSTANT {
            return select(-1, i, i >= 0 && i < n);
        }
        case BORDER_REFLECT {
            return reflect_index(i, n);
        }
        default {
            return clamp(i, 0, n - 1);
        }
    }
}

// The source pixel at raw index (ix, iy), border-mapped. A row outside the uploaded window reads
// the fill value (the driver's window covers every row a sample needs; this guards the buffer).
fn fetch(ix: i32, iy: i32) -> vec4<f32> {
    let x = border_index(ix, i32(sp.src_width));
    let y = border_index(iy, i32(sp.src_height));
    let wy = y - i32(sp.src_row0);
    if x < 0 || y < 0 || wy < 0 || wy >= i32(sp.src_rows) {
        return sp.fill;
    }
    return load_pixel(u32(x), u32(wy));
}

// The bicubic convolution kernel w(t), a = CUBIC_A.
fn cubic_kernel(t0: f32) -> f32 {
    let t = abs(t0);
    let a = CUBIC_A;
    if t <= 1.0 {
        return ((a + 2.0) * t - (a + 3.0)) * t * t + 1.0;
    }
    if t < 2.0 {
        return ((a * t - 5.0 * a) * t + 8.0 * a) * t - 4.0 * a;
    }
    return 0.0;
}

// Weights of the neighbours at floor - 1 .. floor + 2 for fraction f.
fn cubic_weights(f: f32) -> vec4<f32> {
    return vec4(cubic_kernel(1.0 + f), cubic_kernel(f), cubic_kernel(1.0 - f), cubic_kernel(2.0 - f));
}

// NaN test on the bits (immune to fast-math folding of `v != v`).
fn is_nan_f32(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7fffffffu) > 0x7f800000u;
}

struct Sample {
    value: vec4<f32>,
    write: bool,          // false: leave the destination pixel unchanged (Transparent)
}

// The sampled value at (col, row) = c, full-source coordinates.
fn sample_at(c0: vec2<f32>) -> Sample {
    let transparent = BORDER == BORDER_TRANSPARENT;
    if is_nan_f32(c0.x) || is_nan_f32(c0.y) || c0.x == NO_SOURCE || c0.y == NO_SOURCE {
        return Sample(sp.fill, !transparent);
    }
    let c = clamp(c0, vec2(-COORD_LIMIT), vec2(COORD_LIMIT));
    if transparent && (c.x < 0.0 || c.y < 0.0 || c.x > f32(sp.src_width - 1u)
        || c.y > f32(sp.src_height - 1u)) {
        return Sample(vec4(0.0), false);
    }
    let n = floor(c);
    let f = c - n; // exact in f32
    let i = vec2<i32>(n);
    // floor(c + 0.5) without the rounding of the f32 sum.
    let k = i + select(vec2(0), vec2(1), f >= vec2(0.5));
    if BORDER == BORDER_CONSTANT {
        // A footprint wholly outside reads exactly the fill (not fill * sum of weights).
        var lo = i - vec2(1);
        var hi = i + vec2(2);
        if INTERP == INTERP_NEAREST {
            lo = k;
            hi = k;
        } else if INTERP == INTERP_BILINEAR {
            lo = i;
            hi = i + vec2(1);
        }
        if any(hi < vec2(0)) || any(lo >= vec2<i32>(vec2(sp.src_width, sp.src_height))) {
            return Sample(sp.fill, true);
        }
    }
    var acc = vec4(0.0);
    switch INTERP {
        case INTERP_NEAREST {
            acc = fetch(k.x, k.y);
        }
        case INTERP_BILINEAR {
            let wx = vec2(1.0 - f.x, f.x);
            let wy = vec2(1.0 - f.y, f.y);
            for (var j = 0; j < 2; j++) {
                for (var k = 0; k < 2; k++) {
                    acc += (wx[k] * wy[j]) * fetch(i.x + k, i.y + j);
                }
            }
        }
        default {
            let wx = cubic_weights(f.x);
            let wy = cubic_weights(f.y);
            for (var j = 0; j < 4; j++) {
                for (var k = 0; k < 4; k++) {
                    acc += (wx[k] * wy[j]) * fetch(i.x - 1 + k, i.y - 1 + j);
                }
            }
        }
    }
    return Sample(acc, true);
}

// Round half up and clamp to 0..max (NaN -> 0), like `quantize` in src/image.rs.
fn quantize(v: f32, max_value: f32) -> u32 {
    if is_nan_f32(v) {
        return 0u;
    }
    return u32(clamp(floor(v + 0.5), 0.0, max_value));
}

// Replaces `width` (8 or 16) bits at bit offset `bit` of the group's words with `value`.
fn put_bits(words: ptr<function, array<u32, 3>>, bit: u32, width: u32, value: u32) {
    let w = bit / 32u;
    let s = bit % 32u;
    let mask = ((1u << width) - 1u) << s;
    (*words)[w] = ((*words)[w] & ~mask) | ((value << s) & mask);
}

// Encodes pixel `p` of the group into its words.
fn store_pixel(words: ptr<function, array<u32, 3>>, p: u32, v: vec4<f32>) {
    switch FORMAT {
        case FMT_GRAY8 {
            put_bits(words, 8u * p, 8u, quantize(v.x, 255.0));
        }
        case FMT_RGB8 {
            for (var c = 0u; c < 3u; c++) {
                put_bits(words, 8u * (3u * p + c), 8u, quantize(v[c], 255.0));
            }
        }
        case FMT_RGBA8 {
            (*words)[0] = quantize(v.x, 255.0) | (quantize(v.y, 255.0) << 8u)
                | (quantize(v.z, 255.0) << 16u) | (quantize(v.w, 255.0) << 24u);
        }
        case FMT_GRAY16 {
            put_bits(words, 16u * p, 16u, quantize(v.x, 65535.0));
        }
        case FMT_RGBA16 {
            (*words)[0] = quantize(v.x, 65535.0) | (quantize(v.y, 65535.0) << 16u);
            (*words)[1] = quantize(v.z, 65535.0) | (quantize(v.w, 65535.0) << 16u);
        }
        default {
            (*words)[0] = bitcast<u32>(v.x);
        }
    }
}

// All the work of invocation `gid`: group gid.x of output row gid.y of the tile, each pixel
// from the kernel's `sample_pixel(x, y)`. Transparent reads the group's words from `dst` first
// and rewrites only the pixels it samples.
fn remap_group(gid: vec2<u32>) {
    let n = group_pixels();
    let nw = group_words();
    let x0 = gid.x * n;
    if x0 >= sp.dst_width || gid.y >= sp.dst_rows {
        return;
    }
    let base = gid.y * sp.dst_row_words + gid.x * nw;
    var words: array<u32, 3>;
    if BORDER == BORDER_TRANSPARENT {
        for (var i = 0u; i < nw; i++) {
            words[i] = dst[base + i];
        }
    }
    let y = sp.dst_row0 + gid.y;
    for (var p = 0u; p < n; p++) {
        let x = x0 + p;
        if x >= sp.dst_width {
            break;
        }
        let s = sample_pixel(x, y);
        if s.write {
            store_pixel(&words, p, s.value);
        }
    }
    for (var i = 0u; i < nw; i++) {
        dst[base + i] = words[i];
    }
}
