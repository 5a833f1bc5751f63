// Area-filtered remap (Interp::Area): per output pixel the footprint from the LUT's
// differences (central, one-sided at the edges and next to entries with no source), bilinear
// where it does not minify, else bilinear blended with an elliptical weighted average (EWA,
// truncated Gaussian). f32 twin of src/footprint.rs + src/reference/sample.rs (`sample_area`);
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
    max_footprint: f32,   // bound on the footprint's axes (source pixels)
    out_var: f32,         // output-space prefilter variance
    src_var: f32,         // source-space reconstruction variance
    r2: f32,              // squared Mahalanobis cut
    _pad0: u32,
    _pad1: u32,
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

struct Ellipse {
    ok: bool,             // false: bilinear exactly
    t: f32,               // blend from bilinear (0) to the EWA (1)
    q: vec3<f32>,         // q(d) = q.x dx^2 + q.y dx dy + q.z dy^2
    half: vec2<f32>,      // bounding box half-widths
}

// The filter of output pixel (x, y) at its entry c (usable).
fn ellipse_at(x: u32, y: u32, c: vec2<f32>) -> Ellipse {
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
    // M = J J^T with J's columns jx = d(col, row)/dx, jy = d(col, row)/dy.
    let m00 = jx.x * jx.x + jy.x * jy.x;
    let m11 = jx.y * jx.y + jy.y * jy.y;
    let m01 = jx.x * jx.y + jy.x * jy.y;
    let m = (m00 + m11) * 0.5;
    let dd = (m00 - m11) * 0.5;
    let h = sqrt(dd * dd + m01 * m01);
    let l1 = m + h;
    let l2 = max(m - h, 0.0);
    var e: Ellipse;
    let s1 = sqrt(l1);
    // `!(s1 > 1)` also catches NaN.
    if !(s1 > 1.0) {
        e.ok = false;
        return e;
    }
    var v = vec2(m01, h - dd);
    if dd >= 0.0 {
        v = vec2(h + dd, m01);
    }
    let n = sqrt(v.x * v.x + v.y * v.y);
    var uv = vec2(1.0, 0.0);
    if n > 0.0 {
        uv = vec2(v.x / n, v.y / n);
    }
    let cap = ap.max_footprint * ap.max_footprint;
    let c1 = min(l1, cap);
    let c2 = min(l2, cap);
    let dl = c1 - c2;
    let a = ap.out_var * (c2 + dl * uv.x * uv.x) + ap.src_var;
    let b = ap.out_var * dl * uv.x * uv.y;
    let cc = ap.out_var * (c2 + dl * uv.y * uv.y) + ap.src_var;
    let det = a * cc - b * b;
    e.ok = true;
    e.t = min(s1 - 1.0, 1.0);
    e.q = vec3(cc / det, -(2.0 * b) / det, a / det);
    e.half = vec2(sqrt(a * ap.r2), sqrt(cc * ap.r2));
    return e;
}

// The elliptical weighted average around c (clamped), through the border.
fn ewa(c: vec2<f32>, e: Ellipse) -> vec4<f32> {
    let lo = vec2<i32>(ceil(c - e.half));
    let hi = vec2<i32>(floor(c + e.half));
    if BORDER == BORDER_CONSTANT {
        if any(hi < vec2(0)) || any(lo >= vec2<i32>(vec2(sp.src_width, sp.src_height))) {
            return sp.fill;
        }
    }
    let cut = exp(-(ap.r2 * 0.5));
    var acc = vec4(0.0);
    var sum = 0.0;
    for (var iy = lo.y; iy <= hi.y; iy++) {
        let dy = f32(iy) - c.y;
        for (var ix = lo.x; ix <= hi.x; ix++) {
            let dx = f32(ix) - c.x;
            let q = e.q.x * dx * dx + e.q.y * dx * dy + e.q.z * dy * dy;
            if q < ap.r2 {
                let wt = exp(-(q * 0.5)) - cut;
                if wt > 0.0 {
                    acc += wt * fetch(ix, iy);
                    sum += wt;
                }
            }
        }
    }
    if sum > 0.0 {
        return acc / sum;
    }
    return acc;
}

// Output pixel (x, y): bilinear, blended with the EWA where the footprint minifies.
fn sample_area(x: u32, y: u32) -> Sample {
    let c0 = source_coord(x, y);
    let s = sample_at(c0);
    if !s.write || !usable(c0) {
        return s;
    }
    let e = ellipse_at(x, y, c0);
    if !e.ok {
        return s;
    }
    let c = clamp(c0, vec2(-COORD_LIMIT), vec2(COORD_LIMIT));
    let a = ewa(c, e);
    return Sample(s.value + e.t * (a - s.value), true);
}

// remap_group of common/sample.wgsl with `sample_area` per pixel.
fn area_group(gid: vec2<u32>) {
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
        let s = sample_area(x, y);
        if s.write {
            store_pixel(&words, p, s.value);
        }
    }
    for (var i = 0u; i < nw; i++) {
        dst[base + i] = words[i];
    }
}

@compute @workgroup_size(16, 16)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    area_group(gid.xy);
}
