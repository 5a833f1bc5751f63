//! The native [`Interp::Area`](crate::Interp::Area): the f32 twin of the reference's
//! footprint + box mean ([`crate::footprint`]), run by `band.rs` on each band right after its
//! bilinear pass, while the band's LUT rows are in cache: pixels whose footprint does not
//! minify keep that bilinear value; the others get the f32 bilinear blended with the box mean,
//! within 1 level of the reference on 8-bit images.
//!
//! Most pixels of most views do not minify, so the test comes first and cheap: for a pixel
//! inside the table, the central differences and a test of J J^T's larger eigenvalue against
//! 1 without a square root (l1 <= L exactly when L - m00, L - m11 and
//! (L - m00)(L - m11) - m01^2 are all >= 0), with L a little below 1 so that f32 rounding can
//! only send a pixel to the full path ([`box_filter`]), never skip one it would filter. A
//! neighbour with no source (NaN, infinite, or the far-away
//! [`NO_SOURCE`](crate::image::NO_SOURCE)) makes the test fail (NaN or a huge difference), so
//! the full path, with its one-sided differences, decides there.
//!
//! The minified pixels' box samples are gathered per band and sampled together, eight at a
//! time in AVX2 for 8-bit gray and RGBA where their 4 x 4 taps lie inside.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::footprint::{box_filter, jacobian, BoxFilter};

use super::sample::{Source, BICUBIC, BILINEAR};
use super::texel::Texel;

/// The quick test's bound on J J^T's larger eigenvalue: below 1 by far more than f32
/// rounding of these few products, far less than matters (s1 in 0.9995..1 takes the full path,
/// which also finds bilinear there).
const SURELY_BELOW: f32 = 0.999;

/// Whether the footprint with central differences `a`, `b` (d(col, row)/dx) and `c`, `e`
/// (d(col, row)/dy) surely does not minify (module docs): `false` sends the pixel to the full
/// path. NaN anywhere gives `false`.
#[inline(always)]
fn surely_not_minified(a: f32, b: f32, c: f32, e: f32) -> bool {
    let p = SURELY_BELOW - (a * a + c * c);
    let q = SURELY_BELOW - (b * b + e * e);
    let m01 = a * b + c * e;
    (p >= 0.0) & (q >= 0.0) & (p * q >= m01 * m01)
}

/// Whether the CPU has AVX2 (detected at run time; false off x86-64).
#[inline(always)]
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Pixels of a row whose quick test is computed at once (a loop the compiler vectorises).
const CHUNK: usize = 64;

/// For interior entries `x0..x0 + n` of row `y` (n <= [`CHUNK`]): bit k set where entry
/// x0 + k needs the full path. `avx2`: the CPU has it (four entries per vector).
#[inline(always)]
fn full_path_bits(
    map: &[[f32; 2]],
    width: usize,
    y: usize,
    x0: usize,
    n: usize,
    avx2: bool,
) -> u64 {
    // Every read below lies in rows y - 1..=y + 1, columns x0 - 1..=x0 + n.
    assert!(y >= 1 && x0 >= 1 && n <= CHUNK && (y + 1) * width + x0 + n <= map.len());
    let mut done = 0;
    let mut bits = 0;
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: the CPU has AVX2 (detected at run time); the reads are in bounds (assert).
        (bits, done) = unsafe { full_path_bits_avx2(map, width, y * width + x0, n) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    let (x0, n) = (x0 + done, n - done);
    let row = |dy: usize, dx: usize| &map[(y + dy - 1) * width + x0 + dx - 1..][..n];
    let (up, down, left, right) = (row(0, 1), row(2, 1), row(1, 0), row(1, 2));
    let mut need = [false; CHUNK];
    for ((((f, u), d), l), r) in need.iter_mut().zip(up).zip(down).zip(left).zip(right) {
        let a = (r[0] - l[0]) * 0.5;
        let b = (r[1] - l[1]) * 0.5;
        let c = (d[0] - u[0]) * 0.5;
        let e = (d[1] - u[1]) * 0.5;
        *f = !surely_not_minified(a, b, c, e);
    }
    need[..n]
        .iter()
        .enumerate()
        .fold(bits, |m, (k, &f)| m | (u64::from(f) << (k + done)))
}

/// The AVX2 pieces of the quick test, on the table's entries as they lie (col, row
/// interleaved, four entries per vector) with the differences unhalved, so every term is 4 or
/// 16 times the scalar test's, exactly (powers of two).
#[cfg(target_arch = "x86_64")]
mod quick {
    use std::arch::x86_64::*;

    use super::SURELY_BELOW;

    /// The table's floats from `p`.
    pub(super) struct Table {
        pub(super) p: *const f32,
        pub(super) width: usize,
    }

    impl Table {
        /// The differences of the four entries from `j` along x and y, and (4 m00, 4 m11)
        /// of each.
        ///
        /// # Safety
        /// AVX2; entries `j - width - 1..j + width + 5` lie in the table.
        #[inline(always)]
        pub(super) unsafe fn diffs(&self, j: usize) -> (__m256, __m256, __m256) {
            let at = |j: usize| _mm256_loadu_ps(self.p.add(2 * j));
            let dx = _mm256_sub_ps(at(j + 1), at(j - 1));
            let dy = _mm256_sub_ps(at(j + self.width), at(j - self.width));
            (
                dx,
                dy,
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
            )
        }

        /// The exact test's bits of the eight entries from `j`: set where the entry needs
        /// the full path.
        ///
        /// # Safety
        /// As [`Table::diffs`] for `j` and `j + 4`.
        #[inline(always)]
        pub(super) unsafe fn bits8(&self, j: usize) -> u32 {
            !mask8(exact(self.diffs(j)), exact(self.diffs(j + 4))) & 0xFF
        }

        /// The bits of the sixteen entries from `j`: none where the Frobenius bound passes
        /// for all sixteen (half the work of the exact test, every pixel of a view that
        /// magnifies), else the exact test's.
        ///
        /// # Safety
        /// As [`Table::diffs`] for `j`, `j + 4`, `j + 8` and `j + 12`.
        #[inline(always)]
        pub(super) unsafe fn bits16(&self, j: usize) -> u32 {
            let all = _mm256_and_ps(
                _mm256_and_ps(frob(self.diffs(j).2), frob(self.diffs(j + 4).2)),
                _mm256_and_ps(frob(self.diffs(j + 8).2), frob(self.diffs(j + 12).2)),
            );
            if _mm256_movemask_ps(all) == 0xFF {
                return 0;
            }
            self.bits8(j) | self.bits8(j + 8) << 8
        }
    }

    /// 4 L, the bound of every unhalved test.
    #[inline(always)]
    pub(super) unsafe fn bound() -> __m256 {
        _mm256_set1_ps(4.0 * SURELY_BELOW)
    }

    /// Swaps the two floats of each entry.
    #[inline(always)]
    unsafe fn swap(v: __m256) -> __m256 {
        _mm256_permute_ps::<0b10_11_00_01>(v)
    }

    /// The exact test of four entries: lanes pass in pairs.
    #[inline(always)]
    unsafe fn exact((dx, dy, sq): (__m256, __m256, __m256)) -> __m256 {
        let bound = bound();
        let cross = _mm256_add_ps(_mm256_mul_ps(dx, swap(dx)), _mm256_mul_ps(dy, swap(dy)));
        let pq = _mm256_sub_ps(bound, sq);
        let det = _mm256_mul_ps(pq, swap(pq));
        let ok = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(pq, _mm256_setzero_ps()),
            _mm256_cmp_ps::<_CMP_GE_OQ>(det, _mm256_mul_ps(cross, cross)),
        );
        _mm256_and_ps(ok, swap(ok))
    }

    /// One bit per entry of the even lanes of a (entries j..j + 4) and b (j + 4..j + 8).
    #[inline(always)]
    unsafe fn mask8(a: __m256, b: __m256) -> u32 {
        let even = _mm256_shuffle_ps::<0b10_00_10_00>(a, b);
        // (0 1 4 5 | 2 3 6 7) -> (0 1 2 3 4 5 6 7).
        let even = _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(
            even,
        )));
        _mm256_movemask_ps(even) as u32
    }

    /// The Frobenius bound of four entries' (4 m00, 4 m11): all-ones lanes where
    /// 4 (m00 + m11) <= 4 L, so s1^2 <= m00 + m11 <= L (in pairs).
    #[inline(always)]
    unsafe fn frob(sq: __m256) -> __m256 {
        _mm256_cmp_ps::<_CMP_LE_OQ>(_mm256_add_ps(sq, swap(sq)), bound())
    }
}

/// [`full_path_bits`] eight entries at a time from table index `i`: first the Frobenius norm
/// (s1^2 <= m00 + m11, so m00 + m11 <= L skips sixteen entries at half the work: every pixel
/// of a view that magnifies); where one fails, they take the exact test. Returns the bits and
/// the entries done.
///
/// # Safety
/// The CPU must have AVX2; entries `i - width - 1 .. i + width + n + 1` must be in `map`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn full_path_bits_avx2(map: &[[f32; 2]], width: usize, i: usize, n: usize) -> (u64, usize) {
    let t = quick::Table {
        p: map.as_ptr().cast::<f32>(),
        width,
    };
    let mut bits = 0u64;
    let mut k = 0;
    // Sixteen entries at a time by the norm alone where all pass, the usual case.
    while k + 16 <= n {
        bits |= u64::from(t.bits16(i + k)) << k;
        k += 16;
    }
    while k + 8 <= n {
        bits |= u64::from(t.bits8(i + k)) << k;
        k += 8;
    }
    (bits, k)
}

/// The quick test of a whole row's interior, sixteen entries at a time from x = 1: calls
/// `full(x)` for each entry that needs the full path, and returns the number of entries
/// covered (a multiple of 16). The first test of sixteen entries is the cheapest: every lane
/// of (4 m00, 4 m11) at most 2 L (so 4 (m00 + m11) <= 4 L; one maximum per vector instead of
/// the pairs' sums, true of every pixel of a view that magnifies by 1.5 or more), then the
/// Frobenius bound, then the exact test ([`full_path_bits_avx2`]'s).
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_avx2(
    map: &[[f32; 2]],
    width: usize,
    y: usize,
    full: &mut impl FnMut(usize),
) -> usize {
    use std::arch::x86_64::*;
    let n = width.saturating_sub(2) / 16 * 16;
    // Every read lies in rows y - 1..=y + 1 (entries (y - 1) width .. (y + 2) width).
    if y == 0 || (y + 2) * width > map.len() || n == 0 {
        return 0;
    }
    let t = quick::Table {
        p: map.as_ptr().cast::<f32>(),
        width,
    };
    let i = y * width + 1;
    // The entries left of, right of, above and below entry i (x = 1, so the left one is
    // the row's first), read by constant offsets from one index.
    let (left, right, up, down) = (
        t.p.add(2 * (i - 1)),
        t.p.add(2 * (i + 1)),
        t.p.add(2 * (i - width)),
        t.p.add(2 * (i + width)),
    );
    let half = _mm256_castps_si256(_mm256_set1_ps(2.0 * SURELY_BELOW));
    let mut k = 0;
    while k < n {
        // (4 m00, 4 m11) of the four entries from k + e.
        let sq = |e: usize| {
            let f = 2 * (k + e);
            let dx = _mm256_sub_ps(_mm256_loadu_ps(right.add(f)), _mm256_loadu_ps(left.add(f)));
            let dy = _mm256_sub_ps(_mm256_loadu_ps(down.add(f)), _mm256_loadu_ps(up.add(f)));
            _mm256_castps_si256(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)))
        };
        // The maximum as unsigned integers: the squares' sums are +0 or more, ordered as
        // their bits are, and a NaN (either sign) or infinity has bits above 2 L, so it
        // reaches the next tests (a float maximum would drop a NaN operand).
        let most = _mm256_max_epu32(
            _mm256_max_epu32(sq(0), sq(4)),
            _mm256_max_epu32(sq(8), sq(12)),
        );
        let above = _mm256_xor_si256(_mm256_max_epu32(most, half), half);
        if _mm256_testz_si256(above, above) == 0 {
            row_avx2_slow(&t, i + k, 1 + k, full);
        }
        k += 16;
    }
    n
}

/// [`row_avx2`]'s sixteen entries from table index `j` (column `x` of its row) where the
/// cheapest test fails: the Frobenius bound, then the exact test, and `full(x + k)` for each
/// entry k that needs the full path. Out of line, so that the loop keeps its registers.
///
/// # Safety
/// As [`row_avx2`]'s reads of those entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn row_avx2_slow(t: &quick::Table, j: usize, x: usize, full: &mut impl FnMut(usize)) {
    let mut bits = t.bits16(j);
    while bits != 0 {
        full(x + bits.trailing_zeros() as usize);
        bits &= bits - 1;
    }
}

/// Where a band's boxes come from: decided per pixel under the footprint bound (the LUT's
/// differences, [`minified`]), or listed in a LUT's [`AreaTable`].
#[derive(Clone, Copy)]
pub(super) enum Boxes<'a> {
    Decide(f32),
    Listed(&'a AreaTable),
}

/// The boxes of a row's pixels that minify, in increasing x.
trait RowBoxes {
    fn each(&self, y: usize, f: impl FnMut(usize, &BoxFilter<f32>));
}

/// [`Boxes::Decide`]: the quick test, then the full path.
struct Decided<'a> {
    map: &'a [[f32; 2]],
    width: usize,
    height: usize,
    max: f32,
    avx2: bool,
}

impl RowBoxes for Decided<'_> {
    #[inline(always)]
    fn each(&self, y: usize, mut f: impl FnMut(usize, &BoxFilter<f32>)) {
        let (map, width, height) = (self.map, self.width, self.height);
        // The edge columns take the full path (one-sided differences), the inside the quick
        // test first.
        candidates(map, width, height, y, self.avx2, |x| {
            if let Some(e) = minified(map, width, height, x, y, self.max) {
                f(x, &e);
            }
        });
    }
}

impl RowBoxes for AreaTable {
    #[inline(always)]
    fn each(&self, y: usize, mut f: impl FnMut(usize, &BoxFilter<f32>)) {
        for l in self.row(y) {
            f(l.x as usize, &l.f);
        }
    }
}

/// Overwrites the pixels of one band `out` (bilinear already, or what a Transparent border
/// keeps) whose footprint minifies with the area filter's value, their boxes from `boxes`.
/// `map` (`width` per row) holds the band's rows from its row `row0` and the rows next to
/// them that the image has: its first and last rows are the image's edges when the band has
/// no row beyond them (a listed table is the whole LUT's).
pub(super) fn band<T: Texel, const C: usize>(
    source: &Source<'_>,
    map: &[[f32; 2]],
    width: usize,
    row0: usize,
    out: &mut [u8],
    boxes: Boxes<'_>,
) {
    let avx2 = has_avx2();
    match boxes {
        Boxes::Decide(max) => {
            let height = map.len() / width.max(1);
            let d = Decided {
                map,
                width,
                height,
                max,
                avx2,
            };
            band_of::<T, C>(source, map, width, row0, out, avx2, &d);
        }
        Boxes::Listed(t) => band_of::<T, C>(source, map, width, row0, out, avx2, t),
    }
}

/// [`band`] with the boxes of `boxes` (one monomorphised loop for each source of boxes).
fn band_of<T: Texel, const C: usize>(
    source: &Source<'_>,
    map: &[[f32; 2]],
    width: usize,
    row0: usize,
    out: &mut [u8],
    avx2: bool,
    boxes: &impl RowBoxes,
) {
    let px = C * T::BYTES;
    let cubic = source.box_source();
    let mut batch = Batch::<C>::new();
    let stride = width * px;
    for r in 0..out.len() / stride.max(1) {
        let y = row0 + r;
        boxes.each(y, |x, e| {
            batch.queue::<T>(source, map[y * width + x], r * stride + x * px, e);
            if batch.points.len() >= FLUSH_POINTS {
                batch.flush::<T>(&cubic, out, avx2);
            }
        });
    }
    batch.flush::<T>(&cubic, out, avx2);
}

/// Calls `full(x)` for each interior entry x (1..width - 1) of row `y` (0 < y < height - 1)
/// that the quick test sends to the full path, in increasing x: sixteen entries at a time
/// over the whole row in AVX2 ([`row_avx2`]) where the CPU has it, the rest by
/// [`full_path_bits`] in chunks.
#[inline(always)]
fn interior_full_path(
    map: &[[f32; 2]],
    width: usize,
    y: usize,
    avx2: bool,
    mut full: impl FnMut(usize),
) {
    let mut x0 = 1;
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: the CPU has AVX2 (detected at run time); `row_avx2` checks its bounds.
        x0 += unsafe { row_avx2(map, width, y, &mut full) };
    }
    while x0 < width - 1 {
        let n = CHUNK.min(width - 1 - x0);
        let mut bits = full_path_bits(map, width, y, x0, n, avx2);
        while bits != 0 {
            let k = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            full(x0 + k);
        }
        x0 += n;
    }
}

/// The box of pixel (`x`, `y`) where its footprint minifies (the full path's decision).
#[inline(always)]
fn minified(
    map: &[[f32; 2]],
    width: usize,
    height: usize,
    x: usize,
    y: usize,
    max: f32,
) -> Option<BoxFilter<f32>> {
    jacobian::<f32>(map, width, height, x, y).and_then(|j| box_filter(j, max))
}

/// Calls `full(x)` for every pixel of row `y` that the full path must decide: every pixel of
/// the first and last rows (and of images under 3 wide), else the two edge columns and the
/// interior pixels the quick test sends ([`interior_full_path`]).
#[inline(always)]
fn candidates(
    map: &[[f32; 2]],
    width: usize,
    height: usize,
    y: usize,
    avx2: bool,
    mut full: impl FnMut(usize),
) {
    if y == 0 || y + 1 >= height || width < 3 {
        (0..width).for_each(full);
        return;
    }
    full(0);
    full(width - 1);
    interior_full_path(map, width, y, avx2, full);
}

/// A pixel of an [`AreaTable`]: its column and its box.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Listed {
    x: u32,
    f: BoxFilter<f32>,
}

/// The pixels of a whole LUT whose footprint minifies under one bound, with their boxes,
/// row by row: what a remap through the LUT decides per pixel before it samples, done once
/// (`crate::engine::PreparedLut`). A remap through it samples the listed pixels' boxes only.
#[derive(Debug)]
pub(crate) struct AreaTable {
    /// The footprint bound it was built for.
    pub(crate) max: f32,
    /// Row y's pixels.
    rows: Vec<Vec<Listed>>,
}

impl AreaTable {
    /// Row `y`'s listed pixels.
    fn row(&self, y: usize) -> &[Listed] {
        self.rows.get(y).map_or(&[], Vec::as_slice)
    }

    /// The bytes it holds.
    pub(crate) fn bytes(&self) -> usize {
        let listed: usize = self.rows.iter().map(|r| r.capacity()).sum();
        listed * std::mem::size_of::<Listed>()
            + self.rows.capacity() * std::mem::size_of::<Vec<Listed>>()
    }
}

/// The [`AreaTable`] of `map` (`width` entries per row) under the footprint bound `max`: the
/// decisions of [`band`], row by row in parallel. At most one entry (32 bytes) per output
/// pixel and 24 bytes per row, each row reserved fallibly (at most twice its entries while it
/// is built): an error naming it where that memory cannot be had.
pub(crate) fn area_table(map: &[[f32; 2]], width: usize, max: f32) -> Result<AreaTable> {
    let height = map.len() / width.max(1);
    let avx2 = has_avx2();
    let failed = |e: std::collections::TryReserveError| {
        Error::param(
            "area table",
            format!("a row of 32-byte entries could not be allocated: {e}"),
        )
    };
    let mut rows = Vec::new();
    rows.try_reserve_exact(height).map_err(failed)?;
    (0..height)
        .into_par_iter()
        .map(|y| {
            let mut row = Vec::new();
            let mut result = Ok(());
            candidates(map, width, height, y, avx2, |x| {
                if let Some(f) = minified(map, width, height, x, y, max) {
                    if row.len() == row.capacity() && result.is_ok() {
                        result = row.try_reserve(row.len().max(8)).map_err(failed);
                    }
                    if result.is_ok() {
                        row.push(Listed { x: x as u32, f });
                    }
                }
            });
            row.shrink_to_fit();
            result.map(|()| row)
        })
        .collect_into_vec(&mut rows);
    let rows = rows.into_iter().collect::<Result<Vec<_>>>()?;
    Ok(AreaTable { max, rows })
}

/// Box sample points gathered before they are sampled together (a band's worth at most).
const FLUSH_POINTS: usize = 2048;

/// A pixel whose box samples are gathered: its byte offset in the band, its blend, its
/// bilinear value and its samples' range in [`Batch::points`].
struct Pending<const C: usize> {
    at: usize,
    t: f32,
    bilinear: [f32; C],
    points: std::ops::Range<usize>,
}

/// The minified pixels of a band waiting for their box means, and their sample points: the
/// samples are taken together, eight at a time (AVX2, 8-bit gray and RGBA) where they lie
/// inside. Empty (no allocation) in a band that does not minify.
struct Batch<const C: usize> {
    pending: Vec<Pending<C>>,
    points: Vec<[f32; 2]>,
    values: Vec<[f32; C]>,
}

impl<const C: usize> Batch<C> {
    fn new() -> Self {
        Batch {
            pending: Vec::new(),
            points: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Queues the pixel at `point` (its byte offset `at` in the band) whose footprint
    /// minifies with box `e`: its bilinear value (unless the blend is wholly the box mean) and
    /// its box points; nothing where the pixel stays (Transparent).
    #[inline(always)]
    fn queue<T: Texel>(
        &mut self,
        source: &Source<'_>,
        point: [f32; 2],
        at: usize,
        e: &BoxFilter<f32>,
    ) {
        let [col, row] = point;
        let bilinear = if e.t < 1.0 {
            let Some(v) = source.sample::<T, C, BILINEAR>(col, row) else {
                return;
            };
            v
        } else {
            // Wholly the box mean (b + 1 (mean - b) is the mean): no bilinear value, only
            // whether the pixel stays.
            if source.stays(col, row) {
                return;
            }
            [0.0; C]
        };
        let from = self.points.len();
        Source::box_points(col, row, e, &mut self.points);
        self.pending.push(Pending {
            at,
            t: e.t,
            bilinear,
            points: from..self.points.len(),
        });
    }

    /// Samples the queued points (through `cubic`, [`Source::box_source`]) and writes each
    /// queued pixel's blend of bilinear and box mean into `out`.
    fn flush<T: Texel>(&mut self, cubic: &Source<'_>, out: &mut [u8], avx2: bool) {
        if self.pending.is_empty() {
            return;
        }
        let single = |[x, y]: [f32; 2], o: &mut [f32; C]| {
            // Some: the border is not Transparent.
            *o = cubic.sample::<T, C, BICUBIC>(x, y).unwrap_or([0.0; C]);
        };
        self.values.clear();
        self.values.resize(self.points.len(), [0.0; C]);
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if avx2 && T::BYTES == 1 && (C == 1 || C == 4) {
            // SAFETY: the CPU has AVX2 (detected at run time).
            done = unsafe {
                super::simd8::bicubic_values_u8_avx2::<C>(
                    cubic,
                    &self.points,
                    &mut self.values,
                    single,
                )
            };
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = avx2;
        for (p, o) in self.points[done..].iter().zip(&mut self.values[done..]) {
            single(*p, o);
        }
        for p in self.pending.drain(..) {
            let mut acc = [0.0f32; C];
            for v in &self.values[p.points.clone()] {
                for k in 0..C {
                    acc[k] += v[k];
                }
            }
            let n = 1.0 / p.points.len() as f32;
            // SAFETY: `Texel::store` writes initialised values only.
            let o = unsafe { super::texel::as_out(&mut out[p.at..]) };
            for (c, (a, b)) in acc.iter().zip(&p.bilinear).enumerate() {
                T::store(o, c * T::BYTES, b + p.t * (a * n - b));
            }
        }
        self.points.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::footprint::jacobian;

    /// J = R(th) diag(s1, s2) R(ph) as [dcol/dx, drow/dx, dcol/dy, drow/dy].
    fn rotated(s1: f32, s2: f32, th: f32, ph: f32) -> [f32; 4] {
        let (st, ct) = th.sin_cos();
        let (sp, cp) = ph.sin_cos();
        [
            ct * s1 * cp - st * s2 * sp,
            st * s1 * cp + ct * s2 * sp,
            -ct * s1 * sp - st * s2 * cp,
            -st * s1 * sp + ct * s2 * cp,
        ]
    }

    /// The quick test never skips a pixel that the full path filters, on Jacobians around
    /// s1 = 1 in every direction and shear.
    #[test]
    fn the_quick_test_only_skips_what_the_full_path_skips() {
        let mut skipped = 0;
        let mut n = 0;
        for k in 0..4000u32 {
            let f =
                |s: u32| ((k.wrapping_mul(2654435761).wrapping_add(s) % 10007) as f32) / 10007.0;
            let s1 = 0.9 + 0.2 * f(1);
            let s2 = s1 * f(2);
            let (th, ph) = (6.3 * f(3), 6.3 * f(4));
            // J as a 3x3 table around its centre.
            let j = rotated(s1, s2, th, ph);
            let map: Vec<[f32; 2]> = (0..9)
                .map(|i| {
                    let (dx, dy) = ((i % 3) as f32 - 1.0, (i / 3) as f32 - 1.0);
                    [100.0 + j[0] * dx + j[2] * dy, 80.0 + j[1] * dx + j[3] * dy]
                })
                .collect();
            let full = jacobian::<f32>(&map, 3, 3, 1, 1).and_then(|j| box_filter(j, 16.0));
            if full_path_bits(&map, 3, 1, 1, 1, false) == 0 {
                skipped += 1;
                assert!(full.is_none(), "{j:?}: skipped, but s1 = {s1}");
            }
            n += usize::from(full.is_none());
        }
        // Both kinds occur, and the quick test skips nearly all the bilinear ones.
        assert!(
            skipped > 1000 && skipped as f64 >= 0.95 * n as f64,
            "{skipped} of {n}"
        );
        // No source around: never skipped by the quick test unless the full path skips too.
        for bad in [f32::NAN, f32::INFINITY, crate::image::NO_SOURCE] {
            let mut map = vec![[10.0f32, 10.0]; 9];
            map[5] = [bad, bad];
            assert_eq!(full_path_bits(&map, 3, 1, 1, 1, false), 1, "{bad}");
        }
    }

    /// The whole-row AVX2 quick test ([`interior_full_path`]) sends every pixel the full path
    /// filters to it, in order, and otherwise the scalar test's pixels but for rounding at
    /// s1^2 = L ([`check_quick`]), on rows of every width from 3 to 70 and beyond, with
    /// Jacobians of every shape (anisotropic ones whose larger eigenvalue alone is above 1,
    /// which the cheapest test's per-lane bound must not skip) and NaN, infinite or
    /// `NO_SOURCE` entries in any lane.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_row_test_finds_the_scalar_pixels() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut seed = 987654u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        let (mut set, mut all, mut lone, mut differ) = (0, 0, 0, 0);
        let widths: Vec<usize> = (3..=70).chain([97, 130, 131, 257]).collect();
        for trial in 0..600 {
            let width = widths[trial % widths.len()];
            // J = R(th) diag(s1, s2) R(ph): s1 around 1, s2 anywhere below it; every fourth
            // trial nearly rank 1 with its axis at 45 degrees and s1 just above 1, where
            // J J^T's diagonal entries are both about s1^2 / 2: the closest case for the
            // cheapest test (a bound 10% looser skips some of these).
            let (s1, s2, th) = if trial % 4 == 1 {
                (
                    0.98 + 0.08 * rnd(),
                    0.05 * rnd(),
                    std::f32::consts::FRAC_PI_4 + 0.02 * rnd(),
                )
            } else {
                let s1 = 0.5 + 1.0 * rnd();
                (s1, s1 * rnd(), 6.3 * rnd())
            };
            let j = rotated(s1, s2, th, 6.3 * rnd());
            let noise = 0.05 * rnd();
            let mut map: Vec<[f32; 2]> = (0..3 * width)
                .map(|k| {
                    let (x, y) = ((k % width) as f32, (k / width) as f32);
                    [
                        300.0 + j[0] * x + j[2] * y + noise * rnd(),
                        200.0 + j[1] * x + j[3] * y + noise * rnd(),
                    ]
                })
                .collect();
            if trial % 3 == 0 {
                let bad = [f32::NAN, f32::INFINITY, -f32::NAN, crate::image::NO_SOURCE][trial % 4];
                let k = (rnd() * (3 * width) as f32) as usize % (3 * width);
                map[k][(trial / 3) % 2] = bad;
            }
            let mut want = Vec::new();
            interior_full_path(&map, width, 1, false, |x| want.push(x));
            let mut got = Vec::new();
            interior_full_path(&map, width, 1, true, |x| got.push(x));
            differ += check_quick(
                &map,
                width,
                1..width - 1,
                &got,
                &want,
                &format!("trial {trial}, J {j:?}"),
            );
            set += want.len();
            all += width - 2;
            // Pixels that need the full path with one of J J^T's diagonal entries below 1/2
            // (the per-lane bound's own case).
            let (m00, m11) = (j[0] * j[0] + j[2] * j[2], j[1] * j[1] + j[3] * j[3]);
            if !want.is_empty() && m00.min(m11) < 0.5 {
                lone += 1;
            }
        }
        assert!(set > all / 10 && set < all * 9 / 10, "{set} of {all}");
        assert!(lone > 50, "{lone}");
        assert!(differ <= all / 1000, "{differ} of {all} differ");
    }

    /// The AVX2 chunk test gives the scalar one's bits but for rounding at s1^2 = L
    /// ([`check_quick`]), on rows of mixed Jacobians (some minifying, some not, some next to
    /// no source) for every chunk length.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_quick_test_gives_the_scalar_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let width = CHUNK + 2;
        let mut map = vec![[0.0f32; 2]; 3 * width];
        let mut seed = 12345u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        let (mut set, mut all, mut differ) = (0, 0, 0);
        let xs = |bits: u64| {
            (0..64)
                .filter(|k| bits >> k & 1 == 1)
                .map(|k| 1 + k)
                .collect::<Vec<_>>()
        };
        for trial in 0..200 {
            // Each entry: a point near a per-trial scale, so the differences straddle s1 = 1.
            let scale = 0.6 + 0.8 * rnd();
            for (k, e) in map.iter_mut().enumerate() {
                let (x, y) = ((k % width) as f32, (k / width) as f32);
                *e = [
                    50.0 + scale * (x + 0.3 * y) + 0.2 * rnd(),
                    40.0 + scale * (y - 0.2 * x) + 0.2 * rnd(),
                ];
            }
            if trial % 5 == 0 {
                let k = (rnd() * (3 * width) as f32) as usize % (3 * width);
                map[k] = [f32::NAN, f32::NAN];
            }
            for n in 1..=CHUNK {
                let want = full_path_bits(&map, width, 1, 1, n, false);
                let got = full_path_bits(&map, width, 1, 1, n, true);
                let what = format!("trial {trial}, n {n}");
                differ += check_quick(&map, width, 1..1 + n, &xs(got), &xs(want), &what);
                set += want.count_ones();
                all += n as u32;
            }
        }
        // Both kinds of entry occur, in good numbers.
        assert!(set > all / 10 && set < all * 9 / 10, "{set} of {all}");
        assert!(differ as u32 <= all / 1000, "{differ} of {all} differ");
    }

    /// The invariant of the AVX2 quick tests against the scalar one, on row 1 of a 3-row
    /// `map`: `got` (AVX2) is increasing and holds every pixel of `tested` that the full path
    /// filters; where
    /// it differs from `want` (scalar), the full path leaves the pixel alone. They may differ:
    /// the Frobenius and per-lane bounds round differently from the exact test where s1^2 is
    /// within an ulp or so of L, and L < 1 keeps those pixels bilinear. Returns the number of
    /// pixels that differ.
    #[cfg(target_arch = "x86_64")]
    fn check_quick(
        map: &[[f32; 2]],
        width: usize,
        tested: std::ops::Range<usize>,
        got: &[usize],
        want: &[usize],
        what: &str,
    ) -> usize {
        assert!(got.windows(2).all(|w| w[0] < w[1]), "{what}: {got:?}");
        let filters = |x: usize| {
            jacobian::<f32>(map, width, 3, x, 1)
                .and_then(|j| box_filter(j, 16.0))
                .is_some()
        };
        for x in tested {
            assert!(!filters(x) || got.contains(&x), "{what}: pixel {x} skipped");
        }
        let only = |a: &[usize], b: &[usize]| a.iter().filter(|x| !b.contains(x)).count();
        for &x in want.iter().filter(|x| !got.contains(x)) {
            assert!(!filters(x), "{what}: pixel {x}");
        }
        only(got, want) + only(want, got)
    }

    /// A pixel whose neighbour above has no source (NaN, infinite or `NO_SOURCE`) and whose
    /// neighbour below jumps, in a view that magnifies elsewhere, at each of a block's sixteen
    /// positions: only its own lane of the quick tests sees either, and its full path
    /// differences one-sidedly across the jump (s1 = 3), so no quick test may skip it (a
    /// float maximum of the lanes, which drops a NaN operand, would).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn no_source_above_a_jump_is_not_skipped_in_any_lane() {
        let width = 40;
        for avx2 in [false, std::arch::is_x86_feature_detected!("avx2")] {
            for bad in [f32::NAN, -f32::NAN, f32::INFINITY, crate::image::NO_SOURCE] {
                for x in 1..=17 {
                    let mut map: Vec<[f32; 2]> = (0..3 * width)
                        .map(|k| [0.3 * (k % width) as f32, 0.3 * (k / width) as f32])
                        .collect();
                    map[x] = [bad, bad];
                    map[2 * width + x][1] += 3.0;
                    let mut got = Vec::new();
                    interior_full_path(&map, width, 1, avx2, |x| got.push(x));
                    let j = jacobian::<f32>(&map, width, 3, x, 1).unwrap();
                    assert!(box_filter(j, 16.0).is_some(), "{j:?}");
                    assert!(got.contains(&x), "avx2 {avx2}, {bad}, pixel {x}: {got:?}");
                }
            }
        }
    }

    /// A Jacobian at the rounding boundary (found by a review's search: nearly rank 1, J J^T's
    /// diagonal entries both about L / 2): the scalar exact test sends the pixel to the full
    /// path, the Frobenius bound in the AVX2 tests skips it, and the full path leaves it
    /// bilinear (s1 < 1), so both are right.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn a_pixel_at_the_rounding_boundary_is_bilinear_either_way() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let [a, b, c, e] = [0x3f2490b3u32, 0x3f2490b4, 0x3e966137, 0x3e966133].map(f32::from_bits);
        let width = 18;
        let mut map = vec![[0.0f32; 2]; 3 * width];
        // Central differences at pixel (1, 1): (map[w + 2] - map[w]) / 2 and
        // (map[2w + 1] - map[1]) / 2.
        map[width + 2] = [2.0 * a, 2.0 * b];
        map[2 * width + 1] = [2.0 * c, 2.0 * e];
        let (mut got, mut want) = (Vec::new(), Vec::new());
        interior_full_path(&map, width, 1, true, |x| got.push(x));
        interior_full_path(&map, width, 1, false, |x| want.push(x));
        check_quick(&map, width, 1..width - 1, &got, &want, "boundary");
        let j = jacobian::<f32>(&map, width, 3, 1, 1).unwrap();
        assert!(box_filter(j, 16.0).is_none(), "{j:?}");
    }
}
