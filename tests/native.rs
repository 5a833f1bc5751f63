//! The native CPU backend ([`omniwarp::native`]) against the f64 twins over whole images:
//! remap for every format x interpolation x border on a LUT mixing a smooth warp, outside
//! points, NO_SOURCE and NaN; the LUT of every view kind and both projections on the bundled
//! calibration; the fused undistortion; bad input gives errors. Needs no GPU.

mod common;

use glam::DVec2;
use omniwarp::image::{Border, ImageBuf, Interp, PixelFormat, RemapLut, SampleOptions, NO_SOURCE};
use omniwarp::{Engine, Error, OcamModel, Pinhole, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The GPU kernels' bound for f32 vs f64 LUTs over every pixel that has a source.
const LUT_TOL_PX: f64 = 1e-3;

use common::sampling::*;

/// Every format x interp x border on a 203 x 157 source (rows not word-aligned) and a 201 x 149
/// output; Transparent runs over a random destination.
#[test]
fn native_remap_matches_the_twin_for_every_format_interp_and_border() -> TestResult {
    let (sw, sh, w, h) = (203, 157, 201, 149);
    let lut = mixed_lut(w, h, sw, sh, 7);
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(sw, sh, format, 100 + k as u64);
        let dst = random_image(w, h, format, 200 + k as u64);
        let mut line = format!(
            "{format:?}: worst |native - CPU| (samples differing of {})",
            { w * h * format.channels() * BORDERS.len() as u32 }
        );
        for interp in INTERPS {
            let (mut worst, mut differ) = (0.0f64, 0);
            for border in BORDERS {
                let o = opts(format, interp, border);
                let what = format!("{format:?} {interp:?} {border:?}");
                let nat = omniwarp::native::remap(&src, &lut, &o, Some(&dst))?;
                let cpu = omniwarp::cpu::remap(&src, &lut, &o, Some(&dst))?;
                let ((d, ..), n) = compare(&what, &nat, &cpu, &src)?;
                worst = worst.max(d);
                differ += n;
                if border != Border::Transparent {
                    // Without a destination: the same bytes as with one.
                    let none = omniwarp::native::remap(&src, &lut, &o, None)?;
                    if none != nat {
                        return Err(format!("{what}: the destination changed the output").into());
                    }
                }
            }
            line += &format!(" {interp:?} {worst:.3e} ({differ})");
        }
        println!("{line}");
    }
    Ok(())
}

/// 8-bit bilinear runs eight (AVX2) or four (SSE2) pixels at a time where all their
/// footprints lie inside, one by one elsewhere, and 8-bit bicubic eight at a time (AVX2)
/// or one by one: all must give the same bytes. The LUT's rows
/// come in threes: row 3k holds points inside the image (the widest path), row 3k + 1 the same
/// points with every eighth one moved outside (so its groups of eight fail and the first four
/// of each take the four-pixel path), row 3k + 2 with every fourth one outside (the rest go
/// one by one). The width is a multiple of 8, so groups never straddle rows.
#[test]
fn native_group_paths_equal_the_per_pixel_path() -> TestResult {
    let (sw, sh, w, h) = (211u32, 97u32, 64u32, 81u32);
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut map = Vec::with_capacity((w * h) as usize);
    let outside = |row: &[[f32; 2]], every: usize| -> Vec<[f32; 2]> {
        let moved = |(i, &p): (usize, &[f32; 2])| {
            if i % every == every - 1 {
                [-5.0, 3.0]
            } else {
                p
            }
        };
        row.iter().enumerate().map(moved).collect()
    };
    for _ in 0..h / 3 {
        // Anywhere inside, including the last column and row's margin and exact integers.
        let row: Vec<[f32; 2]> = (0..w)
            .map(|i| match i % 16 {
                0 => [0.0, 0.0],
                1 => [(sw - 2) as f32, (sh - 2) as f32],
                2 => [(sw - 1) as f32 - 1e-3, (sh - 1) as f32 - 1e-3],
                _ => [
                    (next() * f64::from(sw - 1)) as f32,
                    (next() * f64::from(sh - 1)) as f32,
                ],
            })
            .collect();
        map.extend_from_slice(&row);
        map.extend(outside(&row, 8));
        map.extend(outside(&row, 4));
    }
    let lut = RemapLut::new(w, h, map)?;
    let cases = [
        (PixelFormat::Gray8, Interp::Bilinear),
        (PixelFormat::Rgba8, Interp::Bilinear),
        (PixelFormat::Rgb8, Interp::Bilinear),
        (PixelFormat::Gray8, Interp::Bicubic),
        (PixelFormat::Rgba8, Interp::Bicubic),
    ];
    for (format, interp) in cases {
        let src = random_image(sw, sh, format, 41);
        let px = format.pixel_bytes() as usize;
        for border in BORDERS {
            let o = opts(format, interp, border);
            let out = omniwarp::native::remap(&src, &lut, &o, None)?;
            let cpu = omniwarp::cpu::remap(&src, &lut, &o, None)?;
            compare(
                &format!("{format:?} {interp:?} {border:?}"),
                &out,
                &cpu,
                &src,
            )?;
            let row_bytes = w as usize * px;
            for (k, rows) in out.data.chunks_exact(3 * row_bytes).enumerate() {
                let (wide, rest) = rows.split_at(row_bytes);
                for (r, every) in [(1, 8), (2, 4)] {
                    let other = &rest[(r - 1) * row_bytes..r * row_bytes];
                    let pixels = wide.chunks_exact(px).zip(other.chunks_exact(px));
                    for (i, (a, b)) in pixels.enumerate() {
                        if i % every != every - 1 && a != b {
                            return Err(format!(
                                "{format:?} {interp:?} {border:?}: col {i}: row {} gives {a:?}, row {} \
                                 (every {every}th point outside) {b:?}",
                                3 * k,
                                3 * k + r
                            )
                            .into());
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// One output pixel per case through a tiny source: the twin's doc example, a 1 x 1 source
/// (every border degenerates), fill values off the grid.
#[test]
fn native_remap_edge_cases() -> TestResult {
    let src = ImageBuf::from_bytes(2, 1, PixelFormat::Gray8, vec![10, 20])?;
    let lut = RemapLut::new(1, 1, vec![[0.25, 0.0]])?;
    let out = omniwarp::native::remap(&src, &lut, &SampleOptions::default(), None)?;
    if out.data != vec![13] {
        return Err(format!(
            "10 + 0.25 * 10 = 12.5 should round to 13, got {:?}",
            out.data
        )
        .into());
    }
    let one = ImageBuf::from_bytes(1, 1, PixelFormat::Rgba8, vec![1, 2, 3, 4])?;
    let lut = mixed_lut(40, 30, 1, 1, 3);
    for interp in INTERPS {
        for border in BORDERS {
            let o = opts(PixelFormat::Rgba8, interp, border);
            let nat = omniwarp::native::remap(&one, &lut, &o, None)?;
            let cpu = omniwarp::cpu::remap(&one, &lut, &o, None)?;
            compare(&format!("1x1 {interp:?} {border:?}"), &nat, &cpu, &one)?;
        }
    }
    Ok(())
}

#[test]
fn native_bad_shapes_are_errors() -> TestResult {
    let src = ImageBuf::new(4, 3, PixelFormat::GrayF32)?;
    let lut = RemapLut::new(2, 2, vec![[0.0, 0.0]; 4])?;
    let opts = SampleOptions::default();
    let wrong_size = ImageBuf::new(3, 2, PixelFormat::GrayF32)?;
    let wrong_format = ImageBuf::new(2, 2, PixelFormat::Gray8)?;
    let mut short = src.clone();
    short.data.pop();
    let mut bad_lut = lut.clone();
    bad_lut.map.pop();
    let cases = [
        (
            "wrong destination size",
            omniwarp::native::remap(&src, &lut, &opts, Some(&wrong_size)),
        ),
        (
            "wrong destination format",
            omniwarp::native::remap(&src, &lut, &opts, Some(&wrong_format)),
        ),
        (
            "short source",
            omniwarp::native::remap(&short, &lut, &opts, None),
        ),
        (
            "short LUT",
            omniwarp::native::remap(&src, &bad_lut, &opts, None),
        ),
    ];
    for (what, r) in cases {
        match r {
            Err(Error::InvalidParameter { .. }) => {}
            other => {
                return Err(format!("{what}: expected a parameter error, got {other:?}").into())
            }
        }
    }
    let mut bad = omniwarp::assets::sample_model();
    bad.ss.clear();
    let view = View::perspective_sf(4.0, 64, 48)?;
    if omniwarp::native::lut(&bad, &view, Projection::Invpol).is_ok() {
        return Err("a model without ss gave a LUT".into());
    }
    if omniwarp::native::undistort(&bad, &view, Projection::Invpol, &src, &opts).is_ok() {
        return Err("a model without ss undistorted".into());
    }
    Ok(())
}

/// Every view kind of the bundled 185° calibration.
fn views(m: &OcamModel) -> Result<Vec<(&'static str, View)>, Error> {
    let k = Pinhole::from_hfov(480, 360, 100f64.to_radians())?;
    Ok(vec![
        ("sf=4", View::perspective_sf(4.0, 480, 360)?),
        (
            "pinhole rotated",
            View::pinhole(k, 480, 360)?.rotated(SO3::from_euler_zyx(0.0, 1.05, 0.2)),
        ),
        (
            "cylindrical 200°",
            View::cylindrical(200f64.to_radians(), None, 640, 240)?
                .rotated(omniwarp::view::rotation_from_ypr(0.0, -0.3, 0.0)),
        ),
        ("full sphere", View::full_sphere(640, 320)?),
        (
            "panoramic",
            View::panoramic(50.0, m.height as f64 / 2.0, 720, 180)?,
        ),
    ])
}

/// The native LUT of every view kind and both projections within [`LUT_TOL_PX`] of the f64
/// twin over every pixel with a source, and with the same pixels without one.
#[test]
fn native_lut_matches_the_twin_for_every_view_kind() -> TestResult {
    let m = omniwarp::assets::sample_model();
    for (name, view) in views(&m)? {
        for projection in [Projection::Invpol, Projection::Exact] {
            let nat = omniwarp::native::lut(&m, &view, projection)?;
            let cpu = omniwarp::cpu::lut_f64(&m, &view, projection)?;
            let (mut worst, mut at, mut compared) = (0.0f64, (0, 0), 0u64);
            for y in 0..view.height {
                for x in 0..view.width {
                    let g = nat.at(x, y);
                    match cpu[(y * view.width + x) as usize] {
                        Some(c) if g[0] != NO_SOURCE => {
                            compared += 1;
                            let e = DVec2::new(g[0] as f64, g[1] as f64).distance(c);
                            if e > worst {
                                (worst, at) = (e, (x, y));
                            }
                        }
                        None if g == [NO_SOURCE; 2] => {}
                        c => {
                            return Err(format!(
                            "{name} {projection:?}: pixel (x {x}, y {y}): native {g:?}, CPU {c:?}"
                        )
                            .into())
                        }
                    }
                }
            }
            println!(
                "{name} {projection:?}: worst |native - CPU| {worst:.3e} px at (x {}, y {}),                  {compared} pixels",
                at.0, at.1
            );
            if worst > LUT_TOL_PX {
                let (x, y) = at;
                return Err(format!(
                    "{name} {projection:?}: pixel (x {x}, y {y}): native {:?} vs CPU {:?}:                      {worst:e} px > {LUT_TOL_PX:e}",
                    nat.at(x, y),
                    cpu[(y * view.width + x) as usize]
                )
                .into());
            }
        }
    }
    Ok(())
}

/// The fused undistortion: within the remap bounds of the twin's LUT + remap, and the same
/// bytes as the native LUT + remap.
/// Nearest neighbour: the f32 mapping (within [`LUT_TOL_PX`] of the f64 one) may pick the
/// other pixel where the f64 point lies that close to a pixel boundary (k + 0.5), or to the
/// image's first or last pixel centre (a Transparent border's inside test); nowhere else may
/// the outputs differ. Returns the number of such pixels.
fn nearest_flips(
    what: &str,
    nat: &ImageBuf,
    cpu: &ImageBuf,
    m: &OcamModel,
    view: &View,
    src: &ImageBuf,
) -> Result<usize, Box<dyn std::error::Error>> {
    let twin = omniwarp::cpu::lut(m, view, Projection::Invpol)?;
    let near = |c: f64, n: u32| {
        let f = (c - 0.5).rem_euclid(1.0);
        f.min(1.0 - f) < LUT_TOL_PX
            || c.abs() < LUT_TOL_PX
            || (c - f64::from(n - 1)).abs() < LUT_TOL_PX
    };
    let px = nat.format.pixel_bytes() as usize;
    let mut flips = 0;
    for (i, (a, b)) in nat
        .data
        .chunks_exact(px)
        .zip(cpu.data.chunks_exact(px))
        .enumerate()
    {
        if a == b {
            continue;
        }
        let [col, row] = twin.map[i];
        let (col, row) = (f64::from(col), f64::from(row));
        if !(near(col, src.width) || near(row, src.height)) {
            let (x, y) = (i as u32 % nat.width, i as u32 / nat.width);
            return Err(format!(
                "{what}: pixel (x {x}, y {y}) differs ({a:?} vs {b:?}) at source ({col}, {row}), \
                 not within {LUT_TOL_PX} px of a pixel boundary"
            )
            .into());
        }
        flips += 1;
    }
    Ok(flips)
}

#[test]
fn native_undistort_matches_the_twin() -> TestResult {
    let m = omniwarp::assets::sample_model();
    let src = random_image(m.width, m.height, PixelFormat::Rgba8, 5);
    for (name, view) in views(&m)?.into_iter().take(3) {
        for (interp, border) in [
            (Interp::Bilinear, Border::Constant),
            (Interp::Bicubic, Border::Reflect),
            (Interp::Nearest, Border::Transparent),
        ] {
            // The library's entry points take only fills the format can hold (the engines'
            // own clamping of odd fills is tested through remap above).
            let o = SampleOptions {
                fill: [37.0, 128.0, 255.0, 0.0],
                ..opts(src.format, interp, border)
            };
            let what = format!("undistort {name} {interp:?} {border:?}");
            let nat = Engine::Native.undistort(&m, &view, Projection::Invpol, &src, &o)?;
            let cpu = Engine::Reference.undistort(&m, &view, Projection::Invpol, &src, &o)?;
            if interp == Interp::Nearest {
                let flips = nearest_flips(&what, &nat, &cpu, &m, &view, &src)?;
                println!("{what}: {flips} pixels pick the neighbour across a boundary");
            } else {
                let ((d, ..), differ) = compare(&what, &nat, &cpu, &src)?;
                println!("{what}: worst |native - CPU| {d} ({differ} samples differ)");
            }
            let lut = omniwarp::native::lut(&m, &view, Projection::Invpol)?;
            if omniwarp::native::remap(&src, &lut, &o, None)? != nat {
                return Err(format!("{what}: fused and LUT + remap differ").into());
            }
        }
    }
    Ok(())
}

/// The unprojection map: the twin's rays in f32.
#[test]
fn native_unprojection_matches_the_twin() -> TestResult {
    let m = omniwarp::assets::sample_model();
    let r = SO3::from_euler_zyx(0.1, 0.2, 0.3);
    let nat = omniwarp::native::unproject_map(&m, &r)?;
    let cpu = omniwarp::cpu::unproject_map(&m, &r)?;
    let worst = nat
        .iter()
        .zip(&cpu)
        .map(|(a, b)| (a.as_dvec3() - *b).length())
        .fold(0.0, f64::max);
    // f32 rounding of unit vectors: 3 components of at most 2^-25 each.
    if nat.len() != cpu.len() || worst > 1e-7 {
        return Err(format!("{} vs {} rays, worst {worst:e}", nat.len(), cpu.len()).into());
    }
    Ok(())
}
