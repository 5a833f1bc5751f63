// Area-filtered remap (Interp::Area): per output pixel the footprint from the LUT's
// differences (central, one-sided at the edges and next to entries with no source), bilinear
// where it does not minify, else bilinear blended with the mean of bicubic samples over a
// box along the footprint's axes, each side sqrt(s^2 - 1) for the footprint's axis s (a
// midpoint rule, one sample per source pixel of s). f32 twin of src/footprint.rs +
// src/reference/sample.rs (`sample_area`);
// the design is documented in src/footprint.rs. Runs with INTERP = INTERP_BILINEAR.

@group(0) @binding(0) var<uniform> sp: SampleParams;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;
// The LUT rows of this tile plus one row above and below where the LUT has them:
// (col, row) per output pixel, ((y - ap.lut_row0) * width + x).
@group(0) @binding(3) var<storage, read> lut: array<vec2<f32>>;
@group(0) @binding(4) var<uniform> ap: AreaParams;

struct AreaParams {
    lut_row0: u32,        // global LUT row of lut[0]
    lut_height: u32,      // the LUT's height
    max_footprint: f32,   // bound on the footprint's sides (source pixels)
    blend: f32,           // the blend's width in s1 (BLEND in src/footprint.rs)
}

fn source_coord(x: u32, y: u32) -> vec2<f32> {
    return lut[(y - ap.lut_row0) * sp.dst_width + x];
}

// A LUT entry usable for differencing: finite and not NO_SOURCE.
fn usable(p: vec2<f32>) -> bool {
    let e = vec2(0x7f800000u);
    let finite = all((bitcast<vec2<u32>>(p) & e) != e);
    return finite && p.x != NO_SOURCE && p.y != NO_SOURCE;
}

// The derivative along one axis from the entries before (a) and after (b) c.
fn diff(a_ok: bool, a: vec2<f32>, c: vec2<f32>, b_ok: bool, b: vec2<f32>) -> vec2<f32> {
    if a_ok && b_ok {
        return (b - a) * 0.5;
    }
    if b_ok {
        return b - c;
    }
    if a_ok {
        return c - a;
    }
    return vec2(0.0);
}

struct BoxFilter {
    ok: bool,             // false: bilinear exactly
    t: f32,               // blend from bilinear (0) to the box mean (1)
    a: vec2<f32>,         // the box's sides in the source (the footprint's axes, shortened)
    b: vec2<f32>,
    n: vec2<u32>,         // samples along each side
}

// One side of the box along the unit axis ax of the footprint, l that axis's squared length:
// the side sqrt(l - 1) (the source's own pixels already average over one pixel), one sample
// per source pixel of the axis's length sqrt(l), both bounded.
fn box_side(ax: vec2<f32>, l: f32, n: ptr<function, u32>) -> vec2<f32> {
    let len = min(sqrt(max(l - 1.0, 0.0)), ap.max_footprint);
    *n = u32(max(ceil(min(sqrt(l), ap.max_footprint) - 1.0 / 1024.0), 1.0));
    return ax * len;
}

// The filter of output pixel (x, y) at its entry c (usable).
fn box_at(x: u32, y: u32, c: vec2<f32>) -> BoxFilter {
    let w = sp.dst_width;
    var l = vec2(0.0);
    var r = vec2(0.0);
    var u = vec2(0.0);
    var d = vec2(0.0);
    if x > 0u {
        l = source_coord(x - 1u, y);
    }
    if x + 1u < w {
        r = source_coord(x + 1u, y);
    }
    if y > 0u {
        u = source_coord(x, y - 1u);
    }
    if y + 1u < ap.lut_height {
        d = source_coord(x, y + 1u);
    }
    // Entries clamped to +-2^20 (JACOBIAN_LIMIT in src/footprint.rs).
    let lim = vec2(1048576.0);
    let jx = clamp(diff(x > 0u && usable(l), l, c, x + 1u < w && usable(r), r), -lim, lim);
    let jy = clamp(diff(y > 0u && usable(u), u, c, y + 1u < ap.lut_height && usable(d), d), -lim, lim);
    // The largest eigenvalue of J J^T, J's columns jx = d(col, row)/dx, jy = d(col, row)/dy.
    let m00 = jx.x * jx.x + jy.x * jy.x;
    let m11 = jx.y * jx.y + jy.y * jy.y;
    let m01 = jx.x * jx.y + jy.x * jy.y;
    let m = (m00 + m11) * 0.5;
    let dd = (m00 - m11) * 0.5;
    let h = sqrt(dd * dd + m01 * m01);
    let s1 = sqrt(m + h);
    var e: BoxFilter;
    // `!(s1 > 1)` also catches NaN.
    if !(s1 > 1.0) {
        e.ok = false;
        return e;
    }
    e.ok = true;
    e.t = min((s1 - 1.0) / ap.blend, 1.0);
    // The major axis (J J^T's eigenvector of m + h, from the better conditioned row of
    // J J^T - (m + h) I), the minor one at 90 degrees.
    var ax = vec2(1.0, 0.0);
    if h > 0.0 {
        if dd >= 0.0 {
            ax = vec2(dd + h, m01);
        } else {
            ax = vec2(m01, h - dd);
        }
        ax = ax / sqrt(ax.x * ax.x + ax.y * ax.y);
    }
    var na = 1u;
    var nb = 1u;
    e.a = box_side(ax, m + h, &na);
    e.b = box_side(vec2(-ax.y, ax.x), max(m - h, 0.0), &nb);
    e.n = vec2(na, nb);
    return e;
}

// Bicubic at c (finite), through the border; Transparent reads the nearest edge pixel (fetch).
fn cubic_at(c: vec2<f32>) -> vec4<f32> {
    let n = floor(c);
    let f = c - n;
    let i = vec2<i32>(n);
    if BORDER == BORDER_CONSTANT {
        // A footprint wholly outside reads exactly the fill (as sample_at).
        let lo = i - vec2(1);
        let hi = i + vec2(2);
        if any(hi < vec2(0)) || any(lo >= vec2<i32>(vec2(sp.src_width, sp.src_height))) {
            return sp.fill;
        }
    }
    let wx = cubic_weights(f.x);
    let wy = cubic_weights(f.y);
    var acc = vec4(0.0);
    for (var j = 0; j < 4; j++) {
        for (var k = 0; k < 4; k++) {
            acc += (wx[k] * wy[j]) * fetch(i.x - 1 + k, i.y - 1 + j);
        }
    }
    return acc;
}

// The mean of the box's bicubic samples around c (clamped).
fn box_mean(c: vec2<f32>, e: BoxFilter) -> vec4<f32> {
    var acc = vec4(0.0);
    for (var j = 0u; j < e.n.y; j++) {
        let v = (f32(j) + 0.5) / f32(e.n.y) - 0.5;
        for (var i = 0u; i < e.n.x; i++) {
            let u = (f32(i) + 0.5) / f32(e.n.x) - 0.5;
            acc += cubic_at(vec2(c.x + u * e.a.x + v * e.b.x, c.y + u * e.a.y + v * e.b.y));
        }
    }
    return acc * (1.0 / f32(e.n.x * e.n.y));
}

// Output pixel (x, y): bilinear, blended with the box mean where the footprint minifies.
fn sample_area(x: u32, y: u32) -> Sample {
    let c0 = source_coord(x, y);
    let s = sample_at(c0);
    if !s.write || !usable(c0) {
        return s;
    }
    let e = box_at(x, y, c0);
    if !e.ok {
        return s;
    }
    let c = clamp(c0, vec2(-COORD_LIMIT), vec2(COORD_LIMIT));
    let a = box_mean(c, e);
    return Sample(s.value + e.t * (a - s.value), true);
}

// common/sample.wgsl's remap_group samples each pixel here.
fn sample_pixel(x: u32, y: u32) -> Sample {
    return sample_area(x, y);
}

@compute @workgroup_size(16, 16)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    remap_group(gid.xy);
}
