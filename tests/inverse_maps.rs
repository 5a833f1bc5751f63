//! Inverse maps (for every fisheye pixel, the output-view pixel it lands on) against the forward
//! map they invert, on the bundled 185° lens, the synthetic 224° lens and a lens of every other
//! model, for every view kind; and STMap export against the STMap definition.

mod common;

use std::f64::consts::PI;

use glam::DVec2;
use omniwarp::image::{RemapLut, NO_SOURCE};
use omniwarp::view::{inverse_lut, inverse_map, rotation_from_ypr};
use omniwarp::{Camera, ModelKind, Pinhole, Projection, View};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Round trip tolerance (px) of inverse then forward, both f64 (the forward with the exact
/// projection: OCamCalib's is an iterative inverse of cam2world); measured at most 2.3e-12 px
/// over every lens and view here.
const ROUND_TRIP_PX: f64 = 1e-9;

fn cameras() -> Vec<(String, Camera)> {
    let mut out = vec![
        ("ocam 185°".to_string(), omniwarp::assets::sample_camera()),
        ("ocam 224°".to_string(), Camera::from(common::wide_lens())),
    ];
    for kind in [
        ModelKind::Kb4,
        ModelKind::Ds,
        ModelKind::Eucm,
        ModelKind::Ucm,
        ModelKind::Mei,
        ModelKind::Fov,
        ModelKind::Radtan,
    ] {
        out.push((
            kind.to_string(),
            omniwarp::workloads::camera(kind, 320, 240).expect("a workload camera"),
        ));
    }
    out
}

fn views(camera: &Camera) -> Vec<(&'static str, View)> {
    let (w, h) = (camera.width(), camera.height());
    let c = camera.centre();
    let rot = rotation_from_ypr(0.6, -0.3, 0.2);
    vec![
        ("sf", View::perspective_sf(4.0, 200, 150).unwrap()),
        (
            "pinhole rotated",
            View::pinhole(
                Pinhole {
                    fx: 90.0,
                    fy: 80.0,
                    cx: 101.3,
                    cy: 70.2,
                    skew: 0.7,
                },
                210,
                160,
            )
            .unwrap()
            .rotated(rot),
        ),
        (
            "cylindrical 360°",
            View::cylindrical(2.0 * PI, Some(2.0), 360, 120).unwrap(),
        ),
        (
            "cylindrical 120° rotated",
            View::cylindrical(2.0 * PI / 3.0, None, 160, 90)
                .unwrap()
                .rotated(rot),
        ),
        ("equirect sphere", View::full_sphere(360, 180).unwrap()),
        (
            // A window that starts past +180°: the longitude wraps into it.
            "equirect 90..450° rotated",
            View::equirect((PI / 2.0, 2.5 * PI), (-1.2, 1.0), 300, 140)
                .unwrap()
                .rotated(rot),
        ),
        (
            "equirect window",
            View::equirect((-1.0, 0.8), (-0.5, 0.9), 120, 100).unwrap(),
        ),
        (
            "panoramic",
            View::panoramic(
                0.05 * f64::from(w.min(h)),
                0.45 * f64::from(w.min(h)) + c.x.fract(),
                400,
                100,
            )
            .unwrap(),
        ),
    ]
}

fn inside(view: &View, p: DVec2) -> bool {
    let (w, h) = (f64::from(view.width) - 0.5, f64::from(view.height) - 0.5);
    (-0.5..=w).contains(&p.x) && (-0.5..=h).contains(&p.y)
}

/// Every fisheye pixel with an inverse lands inside the view and the forward map of that point
/// is the fisheye pixel again; the f32 LUT is the f64 map rounded; and every view pixel at
/// least 2 px inside the border shows a fisheye point whose nearest pixel, where it has a ray,
/// has an inverse (no pixel is wrongly left without one).
#[test]
fn inverse_then_forward_is_the_identity_on_every_model_and_view() -> TestResult {
    for (cname, camera) in cameras() {
        let proj = camera.projector();
        let (fw, fh) = (camera.width() as usize, camera.height() as usize);
        for (vname, view) in views(&camera) {
            let inv = inverse_map(&camera, &view)?;
            assert_eq!(inv.len(), fw * fh);
            let lut = inverse_lut(&camera, &view)?;
            assert_eq!((lut.width as usize, lut.height as usize), (fw, fh));
            let (mut worst, mut landed) = (0.0f64, 0usize);
            for (k, p) in inv.iter().enumerate() {
                let (row, col) = ((k / fw) as f64, (k % fw) as f64);
                let e = lut.map[k];
                let Some(o) = p else {
                    assert_eq!(e, [NO_SOURCE; 2], "{cname} {vname} ({row}, {col})");
                    continue;
                };
                assert_eq!(
                    e,
                    [o.x as f32, o.y as f32],
                    "{cname} {vname}: f32 = f64 rounded"
                );
                assert!(inside(&view, *o), "{cname} {vname}: {o} outside");
                landed += 1;
                let s = view
                    .source(&proj, Projection::Exact, o.y, o.x)
                    .unwrap_or_else(|| panic!("{cname} {vname} ({row}, {col}) -> {o}: no source"));
                let err = s.distance(DVec2::new(col, row));
                assert!(
                    err < ROUND_TRIP_PX,
                    "{cname} {vname}: fisheye ({row}, {col}) -> view {o} -> fisheye {s}: {err:e} px"
                );
                worst = worst.max(err);
            }
            // Completeness: interior view pixels whose source is inside the fisheye image.
            let (mut checked, mut missing) = (0usize, vec![]);
            for i in 2..view.height.saturating_sub(2) {
                for j in 2..view.width.saturating_sub(2) {
                    let Some(s) = view.source(&proj, Projection::Exact, f64::from(i), f64::from(j))
                    else {
                        continue;
                    };
                    let (c, r) = (s.x.round(), s.y.round());
                    if c < 0.0 || r < 0.0 || c >= fw as f64 || r >= fh as f64 {
                        continue;
                    }
                    // A pixel past the lens' validity edge has no ray, so no inverse.
                    if camera.cam2world(r, c).is_none() {
                        continue;
                    }
                    checked += 1;
                    if inv[r as usize * fw + c as usize].is_none() {
                        missing.push((i, j, r, c));
                    }
                }
            }
            assert!(
                missing.is_empty(),
                "{cname} {vname}: {} of {checked} view pixels' fisheye pixels have no inverse, e.g. {:?}",
                missing.len(),
                &missing[..missing.len().min(5)]
            );
            println!(
                "{cname:>9} {vname:<26} {landed:>7} fisheye pixels land, round trip {worst:.2e} px, \
                 {checked} view pixels covered"
            );
            assert!(landed > 0 && checked > 0, "{cname} {vname}: an empty test");
        }
    }
    Ok(())
}

/// A perspective view looking along the optical axis: the fisheye pixels it shows are those
/// around the centre, the ones behind it (past 90°) have no inverse, and the distortion centre
/// lands on the principal point.
#[test]
fn the_centre_lands_on_the_principal_point_and_rays_behind_have_none() -> TestResult {
    let camera = omniwarp::assets::sample_camera();
    let view = View::pinhole(
        Pinhole {
            fx: 100.0,
            fy: 100.0,
            cx: 1000.0,
            cy: 1000.0,
            skew: 0.0,
        },
        2001,
        2001,
    )?;
    let c = camera.centre();
    let at = view
        .inverse_pixel(&camera, c.x, c.y)
        .expect("the axis lands");
    assert!(at.distance(DVec2::new(1000.0, 1000.0)) < 1e-9, "{at}");
    let mut behind = 0;
    for row in (0..camera.height()).step_by(7) {
        for col in (0..camera.width()).step_by(7) {
            let Some(ray) = camera.cam2world(f64::from(row), f64::from(col)) else {
                continue;
            };
            let p = view.inverse_pixel(&camera, f64::from(row), f64::from(col));
            // The fisheye looks along -z: a ray with z >= 0 is behind the pinhole.
            if ray.z >= 0.0 {
                assert!(p.is_none(), "({row}, {col}) is behind the view, got {p:?}");
                behind += 1;
            }
        }
    }
    assert!(behind > 0, "the 185° lens sees behind its image plane");
    Ok(())
}

/// A view that is not valid is refused as the forward LUT refuses it.
#[test]
fn a_bad_view_is_refused() {
    let camera = omniwarp::assets::sample_camera();
    let mut view = View::perspective_sf(4.0, 64, 48).unwrap();
    view.kind = omniwarp::ViewKind::PerspectiveSf { sf: f64::NAN };
    let e = inverse_lut(&camera, &view).unwrap_err().to_string();
    assert!(e.contains("sf"), "{e}");
}

fn decode_exr(bytes: &[u8]) -> image::Rgba32FImage {
    image::load_from_memory_with_format(bytes, image::ImageFormat::OpenExr)
        .expect("a readable OpenEXR")
        .to_rgba32f()
}

/// The STMap of the identity map is Nuke's identity STMap: red = (x + 0.5) / W,
/// green = (y + 0.5) / H with y counted from the bottom.
#[test]
fn the_identity_stmap_is_nukes() -> TestResult {
    let (w, h) = (7u32, 5u32);
    let map = (0..h)
        .flat_map(|i| (0..w).map(move |j| [j as f32, i as f32]))
        .collect();
    let lut = RemapLut::new(w, h, map)?;
    let img = decode_exr(&omniwarp::io::stmap::encode_stmap(&lut, w, h)?);
    assert_eq!(img.dimensions(), (w, h));
    for (x, y, px) in img.enumerate_pixels() {
        let y_up = h - 1 - y; // Nuke's row, from the bottom
        let want = [
            ((f64::from(x) + 0.5) / f64::from(w)) as f32,
            ((f64::from(y_up) + 0.5) / f64::from(h)) as f32,
            0.0,
            1.0,
        ];
        assert_eq!(px.0, want, "pixel ({x}, {y})");
    }
    Ok(())
}

/// The STMap of a view's LUT and of its inverse: every pixel is the definition's value of the
/// LUT entry, the coordinates come back to within f32 rounding, no-source entries have alpha 0.
#[test]
fn stmaps_of_a_view_and_its_inverse_hold_the_luts() -> TestResult {
    let camera = omniwarp::assets::sample_camera();
    let view = View::perspective_sf(3.0, 320, 240)?.rotated(rotation_from_ypr(0.3, 0.2, 0.0));
    let forward = omniwarp::Engine::Reference.lut(&camera, &view, Projection::Invpol)?;
    let inverse = inverse_lut(&camera, &view)?;
    for (lut, (sw, sh), what) in [
        (&forward, (camera.width(), camera.height()), "forward"),
        (&inverse, (view.width, view.height), "inverse"),
    ] {
        let dir = std::env::temp_dir().join(format!("omniwarp-stmap-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let path = dir.join(format!("{what}.exr"));
        omniwarp::io::stmap::write_stmap(lut, sw, sh, &path)?;
        let img = decode_exr(&std::fs::read(&path)?);
        std::fs::remove_dir_all(&dir)?;
        assert_eq!(img.dimensions(), (lut.width, lut.height));
        let (mut worst, mut none) = (0.0f64, 0usize);
        for (k, px) in img.pixels().enumerate() {
            let [c, r] = lut.map[k];
            let [red, green, blue, alpha] = px.0;
            if c == NO_SOURCE {
                assert_eq!(px.0, [NO_SOURCE, NO_SOURCE, 0.0, 0.0], "{what} {k}");
                none += 1;
                continue;
            }
            let s = (f64::from(c) + 0.5) / f64::from(sw);
            let t = 1.0 - (f64::from(r) + 0.5) / f64::from(sh);
            assert_eq!([red, green, blue, alpha], [s as f32, t as f32, 0.0, 1.0]);
            // Back to pixels: col = red W - 0.5, row = (1 - green) H - 0.5.
            let col = f64::from(red) * f64::from(sw) - 0.5;
            let row = (1.0 - f64::from(green)) * f64::from(sh) - 0.5;
            worst = worst
                .max((col - f64::from(c)).abs())
                .max((row - f64::from(r)).abs());
        }
        println!(
            "{what}: {none} no-source pixels, pixels back from the STMap within {worst:.1e} px"
        );
        assert!(worst < 1e-3, "{what}: {worst}");
        assert!(none < lut.map.len(), "{what}: all empty");
        if what == "inverse" {
            assert!(none > 0, "the fisheye sees more than the view");
        }
    }
    Ok(())
}

/// The STMap refuses a source of no size and a LUT whose entries do not fill it.
#[test]
fn stmap_refuses_bad_input() {
    let lut = RemapLut::new(2, 2, vec![[0.0, 0.0]; 4]).unwrap();
    let e = omniwarp::io::stmap::encode_stmap(&lut, 0, 10)
        .unwrap_err()
        .to_string();
    assert!(e.contains("STMap source size"), "{e}");
    let bad = RemapLut {
        width: 2,
        height: 2,
        map: vec![[0.0, 0.0]; 3],
    };
    let e = omniwarp::io::stmap::encode_stmap(&bad, 2, 2)
        .unwrap_err()
        .to_string();
    assert!(e.contains("3 entries for 2x2"), "{e}");
}

/// A fisheye rendered from an equirectangular panorama with `remap`-style sources: the inverse
/// map of a full-sphere view gives, for every fisheye pixel, its panorama pixel; remapping the
/// panorama through it is the scene seen by the fisheye, as rendering the scene through the
/// camera directly gives it.
#[test]
fn a_fisheye_rendered_from_an_equirect_panorama() -> TestResult {
    use omniwarp::image::{Border, ImageBuf, Interp, PixelFormat, SampleOptions};
    // A smooth scene on the sphere (continuous at the seam and the poles).
    let scene = |d: glam::DVec3| {
        let d = d.normalize();
        0.5 + 0.3 * (3.0 * d.x).sin() * (2.0 * d.y).cos() + 0.15 * d.z
    };
    let to_image = |w: u32, h: u32, v: &[f64]| {
        let bytes: Vec<u8> = v.iter().flat_map(|&x| (x as f32).to_ne_bytes()).collect();
        ImageBuf::from_bytes(w, h, PixelFormat::GrayF32, bytes)
    };
    let (pw, ph) = (2048u32, 1024u32);
    let pano_view = View::full_sphere(pw, ph)?;
    let mut pano = Vec::with_capacity((pw * ph) as usize);
    for i in 0..ph {
        for j in 0..pw {
            let ray = pano_view
                .ray(f64::from(i), f64::from(j))
                .expect("every pixel has a ray");
            pano.push(scene(ray));
        }
    }
    let pano = to_image(pw, ph, &pano)?;
    let opts = SampleOptions {
        interp: Interp::Bicubic,
        // The seam: the panorama's edge columns are neighbours on the sphere.
        border: Border::Replicate,
        ..SampleOptions::default()
    };
    for (name, camera) in cameras() {
        let lut = inverse_lut(&camera, &pano_view)?;
        let out = omniwarp::Engine::Reference.remap(&pano, &lut, &opts, None)?;
        let got: Vec<f32> = out
            .data
            .chunks_exact(4)
            .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let (mut sum, mut worst, mut n) = (0.0f64, 0.0f64, 0usize);
        for r in 0..camera.height() {
            for c in 0..camera.width() {
                let Some(ray) = camera.cam2world(f64::from(r), f64::from(c)) else {
                    continue;
                };
                let k = (r * camera.width() + c) as usize;
                assert!(lut.map[k][0] != NO_SOURCE, "{name}: ({r}, {c}) has a ray");
                let e = (f64::from(got[k]) - scene(ray)).abs();
                sum += e;
                worst = worst.max(e);
                n += 1;
            }
        }
        let mean = sum / n as f64;
        println!(
            "{name}: mean |error| {mean:.2e}, max {worst:.2e} over {n} pixels (scene range 0..1)"
        );
        // Bicubic sampling of a 2048-wide panorama: the error is the panorama's own sampling.
        assert!(
            mean < 1e-3 && worst < 2e-2,
            "{name}: mean {mean}, max {worst}"
        );
    }
    Ok(())
}
