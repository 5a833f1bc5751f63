//! Lens conversion by fitting (`omniwarp::convert`): fits of the bundled 185° lens and the
//! synthetic 224° lens into kb4, ds, eucm, ucm, each report re-evaluated independently; kb4
//! against a plain unweighted LM; round trips; an exact case; honest refusals; the affine roll.
//! Run with `--nocapture` to see the reports.

mod common;

use std::time::Instant;

use glam::{DVec2, DVec3};
use omniwarp::camera::{Kb4, LensParams, ModelKind};
use omniwarp::convert::{evaluate, fit, report_samples, Fit, FitOptions, FitReport};
use omniwarp::{Camera, OcamCoeffs, OcamModel, Projection, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// A fit in a debug build must stay below this (seconds; measured well under it, see the
/// printed times; the machine is shared).
const MAX_FIT_SECONDS: f64 = 20.0;

fn matsuren() -> Camera {
    omniwarp::assets::sample_camera()
}

fn wide() -> Camera {
    Camera::from(common::wide_lens())
}

fn timed_fit(
    name: &str,
    source: &Camera,
    target: ModelKind,
    opts: &FitOptions,
) -> Result<(Fit, f64), omniwarp::Error> {
    let t0 = Instant::now();
    let f = fit(source, target, opts)?;
    let secs = t0.elapsed().as_secs_f64();
    print_report(name, &f.report, secs);
    Ok((f, secs))
}

fn print_report(name: &str, r: &FitReport, secs: f64) {
    println!(
        "{name} -> {}: rms {:.4} px, max {:.4} px (row {:.0}, col {:.0}, {:.1}°), p99 {:.4} px, \
         rms {:.5}°, covered {:.2}° ({}), {} samples (stride {}), {secs:.2} s",
        r.model,
        r.rms_px,
        r.max_px,
        r.max_at.row,
        r.max_at.col,
        r.max_at.angle_deg,
        r.p99_px,
        r.rms_deg,
        r.max_angle_deg,
        r.coverage,
        r.samples,
        r.stride
    );
    println!(
        "  {}",
        serde_json::to_string(r).expect("a report serializes")
    );
}

/// Fits `source` into each model, checks that the report is what an independent evaluation
/// gives, and that the errors are within the measured bounds `(model, rms, max)`.
fn fits_of(name: &str, source: &Camera, bounds: &[(ModelKind, f64, f64)]) -> TestResult {
    let opts = FitOptions::default();
    let mut bad = Vec::new();
    for &(model, rms, max) in bounds {
        let (f, secs) = timed_fit(name, source, model, &opts)?;
        let again = evaluate(source, &f.camera, f.roll.as_ref(), &opts)?;
        assert_eq!(
            f.report, again,
            "{name} -> {model}: the report is the evaluation"
        );
        assert_eq!(f.camera.kind(), model);
        if !(f.report.rms_px < rms && f.report.max_px < max) {
            bad.push(format!(
                "{name} -> {model}: rms {} (bound {rms}), max {} (bound {max})",
                f.report.rms_px, f.report.max_px
            ));
        }
        assert!(secs < MAX_FIT_SECONDS, "{name} -> {model}: {secs} s");
        assert!(f.report.front_max_px <= f.report.max_px);
        // The report's params are the camera's.
        assert_eq!(f.report.params, f.camera.named_params());
        let json = serde_json::to_value(&f.report)?;
        assert_eq!(json["model"], model.name());
        let obj = json["params"].as_object().expect("params is an object");
        assert_eq!(obj.len(), f.report.params.len());
        for (k, v) in &f.report.params {
            assert_eq!(obj[k].as_f64(), Some(*v), "{k}");
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
    Ok(())
}

#[test]
fn fits_of_the_185_degree_lens() -> TestResult {
    let src = matsuren();
    fits_of(
        "185° lens",
        &src,
        &[
            // Measured (rms, max): kb4 0.392, 0.740; ds 0.516, 1.296; eucm 0.524, 1.243; ucm
            // 0.516, 1.296 px. About 0.4 px of it is the affine's skew no target holds
            // (affine_residual_px 0.73 at the edge).
            (ModelKind::Kb4, 0.45, 0.85),
            (ModelKind::Ds, 0.6, 1.5),
            (ModelKind::Eucm, 0.6, 1.5),
            (ModelKind::Ucm, 0.6, 1.5),
            // mei 0.510, 1.179; fov 0.845, 1.658; ocamcalib (its own model) exact.
            (ModelKind::Mei, 0.6, 1.4),
            (ModelKind::Fov, 0.95, 1.9),
            (ModelKind::Ocamcalib, 1e-6, 1e-5),
        ],
    )
}

#[test]
fn fits_of_the_224_degree_lens() -> TestResult {
    let src = wide();
    fits_of(
        "224° lens",
        &src,
        &[
            // Measured (rms, max): kb4 0.0129, 0.0302; ds 0.962, 2.004; ucm 5.87, 10.84 px;
            // the lens (ss = -300 + 1.2e-3 rho^2) is exactly an EUCM (alpha 0.5, beta 1.44).
            (ModelKind::Kb4, 0.02, 0.05),
            (ModelKind::Ds, 1.1, 2.3),
            (ModelKind::Eucm, 1e-6, 1e-5),
            (ModelKind::Ucm, 6.5, 12.0),
            // mei 0.385, 0.937; fov 12.5, 23.4; ocamcalib (its own model) exact.
            (ModelKind::Mei, 0.45, 1.1),
            (ModelKind::Fov, 14.0, 26.0),
            (ModelKind::Ocamcalib, 1e-6, 1e-5),
        ],
    )
}

/// A plain Levenberg-Marquardt, unweighted, over `samples`, from kb4's naive initial values
/// (fx = fy = the source's pixels per radian at the axis, the source's centre, k = 0).
fn plain_kb4(source: &Camera, samples: &[(DVec2, DVec3)]) -> Camera {
    let c = source.centre();
    let proj = source.projector();
    let d = 1e-4f64;
    let axis = proj
        .world2cam(DVec3::new(d.sin(), 0.0, -d.cos()), Projection::Exact)
        .expect("the axis is seen");
    let f = (axis - c).length() / d;
    let (w, h) = (source.width(), source.height());
    let cam = |p: &[f64]| {
        Camera::new(LensParams::Kb4(Kb4 {
            width: w,
            height: h,
            fx: p[0],
            fy: p[1],
            cx: p[2],
            cy: p[3],
            k: [p[4], p[5], p[6], p[7]],
        }))
        .ok()
    };
    let res = |p: &[f64]| -> Option<Vec<f64>> {
        let cam = cam(p)?;
        let proj = cam.projector();
        let mut r = Vec::with_capacity(2 * samples.len());
        for (px, ray) in samples {
            let q = proj.world2cam(*ray, Projection::Exact)?;
            r.push(q.x - px.x);
            r.push(q.y - px.y);
        }
        Some(r)
    };
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut p = vec![f, f, c.y, c.x, 0.0, 0.0, 0.0, 0.0];
    let mut r = res(&p).expect("the naive start sees every sample");
    let mut lambda = 1e-3;
    for _ in 0..100 {
        let n = p.len();
        let jac: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                let h = 1.5e-8 * p[j].abs().max(1e-2);
                let mut q = p.clone();
                q[j] += h;
                match res(&q) {
                    Some(rq) => rq.iter().zip(&r).map(|(a, b)| (a - b) / h).collect(),
                    None => vec![0.0; r.len()],
                }
            })
            .collect();
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|k| jac[i].iter().zip(&jac[k]).map(|(x, y)| x * y).sum())
                    .collect()
            })
            .collect();
        let g: Vec<f64> = (0..n)
            .map(|i| jac[i].iter().zip(&r).map(|(x, y)| x * y).sum())
            .collect();
        let mut improved = false;
        while lambda < 1e12 {
            let mut m = a.clone();
            for (i, row) in m.iter_mut().enumerate() {
                row[i] += lambda * a[i][i].max(1e-30);
            }
            let step = gauss(m, g.clone());
            let q: Vec<f64> = p.iter().zip(&step).map(|(a, b)| a - b).collect();
            if let Some(rq) = res(&q) {
                if cost(&rq) < cost(&r) {
                    let rel = (cost(&r) - cost(&rq)) / cost(&r);
                    p = q;
                    r = rq;
                    lambda /= 3.0;
                    improved = rel > 1e-14;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    cam(&p).expect("a valid camera")
}

/// Gaussian elimination with partial pivoting.
fn gauss(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for k in 0..n {
        let piv = (k..n)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .expect("rows");
        a.swap(k, piv);
        b.swap(k, piv);
        let pivot = a[k].clone();
        for i in k + 1..n {
            let f = a[i][k] / pivot[k];
            for (x, p) in a[i][k..].iter_mut().zip(&pivot[k..]) {
                *x -= f * p;
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| a[i][j] * x[j]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    x
}

#[test]
fn kb4_is_at_least_as_good_as_a_plain_lm() -> TestResult {
    let opts = FitOptions::default();
    for (name, src) in [("185° lens", matsuren()), ("224° lens", wide())] {
        let ours = fit(&src, ModelKind::Kb4, &opts)?;
        // The plain fit runs on every one of the report's samples.
        let samples = report_samples(&src, None, &opts)?;
        let t0 = Instant::now();
        let plain = plain_kb4(&src, &samples);
        println!(
            "plain LM over {} samples: {:.2} s",
            samples.len(),
            t0.elapsed().as_secs_f64()
        );
        let base = evaluate(&src, &plain, None, &opts)?;
        print_report(&format!("{name} (ours)"), &ours.report, 0.0);
        print_report(&format!("{name} (plain LM)"), &base, 0.0);
        assert!(
            ours.report.max_px <= base.max_px * (1.0 + 1e-6),
            "{name}: max {} against the plain fit's {}",
            ours.report.max_px,
            base.max_px
        );
        // The edge reweighting trades RMS for the largest error (the round kept has an RMS
        // within 25% of our own plain round's, which is the plain LM's optimum).
        assert!(ours.report.p99_px <= base.p99_px * (1.0 + 1e-6));
        assert!(
            ours.report.rms_px <= base.rms_px * 1.3,
            "{name}: rms {} against the plain fit's {}",
            ours.report.rms_px,
            base.rms_px
        );
    }
    Ok(())
}

#[test]
fn round_trip_ocamcalib_kb4_ocamcalib() -> TestResult {
    let src = matsuren();
    let opts = FitOptions::default();
    let (kb4, _) = timed_fit("185° lens", &src, ModelKind::Kb4, &opts)?;
    let (back, _) = timed_fit("its kb4", &kb4.camera, ModelKind::Ocamcalib, &opts)?;
    let again = evaluate(&kb4.camera, &back.camera, None, &opts)?;
    assert_eq!(back.report, again);
    let whole = evaluate(&src, &back.camera, None, &opts)?;
    print_report(
        "185° lens -> kb4 -> ocamcalib, against the original",
        &whole,
        0.0,
    );
    // Measured: kb4 -> ocamcalib rms 0.0728, max 0.1113 px (ss of degree 4); against the
    // original 0.394, 0.778 px (kb4's own 0.392, 0.740).
    assert!(
        back.report.rms_px < 0.1 && back.report.max_px < 0.15,
        "{:?}",
        back.report
    );
    assert!(whole.rms_px < 0.45 && whole.max_px < 0.9, "{whole:?}");
    // The invpol was refitted: the toolbox projection agrees with the exact one.
    assert!(back.camera.ocam().is_some());
    let rt = back.camera.round_trip_error(8, Projection::Invpol);
    println!(
        "  invpol round trip: max {:.5} px, rms {:.5} px",
        rt.max_px, rt.rms_px
    );
    assert!(rt.max_px < 0.01, "{rt:?}");
    Ok(())
}

#[test]
fn a_kb4_camera_fitted_into_kb4_recovers_its_parameters() -> TestResult {
    let truth = omniwarp::workloads::camera(ModelKind::Kb4, 1280, 960)?;
    let (f, _) = timed_fit(
        "kb4 1280x960",
        &truth,
        ModelKind::Kb4,
        &FitOptions::default(),
    )?;
    for ((n, a), (_, b)) in f.camera.named_params().iter().zip(truth.named_params()) {
        let tol = 1e-9 * b.abs().max(1.0);
        assert!((a - b).abs() <= tol, "{n}: {a} against {b}");
    }
    assert!(f.report.max_px < 1e-8, "{}", f.report.max_px);
    // The whole frame (its corners reach further off axis than the image circle).
    let opts = FitOptions {
        full_frame: true,
        ..FitOptions::default()
    };
    let (ff, _) = timed_fit("kb4 1280x960, full frame", &truth, ModelKind::Kb4, &opts)?;
    assert_eq!(ff.report.coverage, "full frame");
    assert!(ff.report.max_angle_deg > f.report.max_angle_deg + 10.0);
    assert!(ff.report.max_px < 1e-8, "{}", ff.report.max_px);
    Ok(())
}

#[test]
fn radtan_is_refused_past_its_field_and_accepted_within_it() -> TestResult {
    let src = matsuren();
    let err = fit(&src, ModelKind::Radtan, &FitOptions::default())
        .expect_err("radtan cannot hold a 185° lens");
    let msg = err.to_string();
    println!("refused: {msg}");
    assert!(msg.contains("85") && msg.contains("max_angle_deg"), "{msg}");
    let opts = FitOptions {
        max_angle_deg: Some(60.0),
        ..FitOptions::default()
    };
    let (f, _) = timed_fit("185° lens within 60°", &src, ModelKind::Radtan, &opts)?;
    assert_eq!(f.report, evaluate(&src, &f.camera, None, &opts)?);
    assert!(f.report.max_angle_deg <= 60.0 && f.report.max_angle_deg > 59.0);
    // Four coefficients (k1 k2 p1 p2) cannot bend a fisheye into a pinhole well; the
    // rational form (8) can.
    assert!(
        f.report.rms_px < 2.5 && f.report.max_px < 8.0,
        "{:?}",
        f.report
    );
    let opts8 = FitOptions {
        radtan_coeffs: Some(8),
        ..opts
    };
    let (f8, _) = timed_fit(
        "185° lens within 60°, 8 coefficients",
        &src,
        ModelKind::Radtan,
        &opts8,
    )?;
    assert_eq!(f8.report, evaluate(&src, &f8.camera, None, &opts8)?);
    assert!(f8.report.rms_px < f.report.rms_px, "{:?}", f8.report);
    Ok(())
}

/// The synthetic 224° lens with a 2° rotation in its affine: A = diag(1, 1 / cos) R(phi).
fn rolled(phi: f64) -> Camera {
    let base = common::wide_lens();
    let (s, c) = phi.sin_cos();
    Camera::from(
        OcamModel::new(OcamCoeffs {
            c,
            d: -s,
            e: s / c,
            ..base.coeffs().clone()
        })
        .expect("a valid lens"),
    )
}

#[test]
fn the_affine_roll_is_absorbed_as_a_rotation() -> TestResult {
    let phi = 2f64.to_radians();
    let src = rolled(phi);
    let plain_opts = FitOptions::default();
    let roll_opts = FitOptions {
        absorb_roll: true,
        ..FitOptions::default()
    };
    let (plain, _) = timed_fit("224° lens rolled 2°", &src, ModelKind::Kb4, &plain_opts)?;
    let (rolled, _) = timed_fit(
        "224° lens rolled 2°, absorbed",
        &src,
        ModelKind::Kb4,
        &roll_opts,
    )?;
    let roll = rolled.roll.expect("a roll");
    let deg = rolled.report.roll_deg.expect("reported");
    assert!((deg - 2.0).abs() < 1e-9, "{deg}");
    assert!(roll.angle_to(&SO3::from_axis_angle(DVec3::Z, phi)) < 1e-12);
    assert_eq!(
        rolled.report,
        evaluate(&src, &rolled.camera, Some(&roll), &roll_opts)?
    );
    // Absorbed, nothing of the affine is left; plain, the rotation shows in the errors.
    assert!(rolled.report.affine_residual_px.expect("ocam") < 1e-9);
    assert!(plain.report.affine_residual_px.expect("ocam") > 10.0);
    assert!(rolled.report.rms_px < 0.5 && plain.report.rms_px > 5.0);
    Ok(())
}

#[test]
fn the_bundled_lens_with_its_roll_absorbed() -> TestResult {
    let src = matsuren();
    let opts = FitOptions {
        absorb_roll: true,
        ..FitOptions::default()
    };
    let (plain, _) = timed_fit("185° lens", &src, ModelKind::Kb4, &FitOptions::default())?;
    let (f, _) = timed_fit("185° lens, roll absorbed", &src, ModelKind::Kb4, &opts)?;
    assert_eq!(f.report, evaluate(&src, &f.camera, f.roll.as_ref(), &opts)?);
    let deg = f.report.roll_deg.expect("a roll");
    // (e - d) / 2 for a near-identity affine (c 1.000305, d -0.000277, e -0.000925).
    assert!((deg - (-0.000324f64).to_degrees()).abs() < 1e-3, "{deg}");
    let (a, b) = (
        f.report.affine_residual_px.expect("ocam"),
        plain.report.affine_residual_px.expect("ocam"),
    );
    assert!(a < b, "{a} {b}");
    assert!(f.report.rms_px <= plain.report.rms_px, "{:?}", f.report);
    Ok(())
}

#[test]
fn colmap_offset_shows_the_files_principal_point() -> TestResult {
    let src = wide();
    let opts = FitOptions {
        colmap_offset: true,
        ..FitOptions::default()
    };
    let f = fit(&src, ModelKind::Kb4, &opts)?;
    let plain = fit(&src, ModelKind::Kb4, &FitOptions::default())?;
    // Same camera (library convention) and errors; only the reported cx, cy move by 0.5.
    assert_eq!(f.camera, plain.camera);
    assert_eq!(f.report.rms_px, plain.report.rms_px);
    for ((n, a), (_, b)) in f.report.params.iter().zip(&plain.report.params) {
        let d = if n == "cx" || n == "cy" { 0.5 } else { 0.0 };
        assert_eq!(*a, b + d, "{n}");
    }
    Ok(())
}

#[test]
fn a_target_resolution_resamples_the_source() -> TestResult {
    let src = wide();
    let opts = FitOptions {
        width: Some(700),
        height: Some(700),
        ..FitOptions::default()
    };
    let (f, _) = timed_fit("224° lens at 700x700", &src, ModelKind::Kb4, &opts)?;
    assert_eq!((f.camera.width(), f.camera.height()), (700, 700));
    assert_eq!(f.report, evaluate(&src, &f.camera, None, &opts)?);
    let full = fit(&src, ModelKind::Kb4, &FitOptions::default())?;
    // Half the pixels: half the focal length; the errors in target pixels about halve.
    let fx = |c: &Camera| c.named_params()[0].1;
    assert!((fx(&f.camera) / fx(&full.camera) - 0.5).abs() < 1e-3);
    assert!(
        f.report.rms_px < 0.75 * full.report.rms_px,
        "{:?}",
        f.report
    );
    // A camera of another size is not evaluated against the full-size source.
    assert!(evaluate(&src, &f.camera, None, &FitOptions::default()).is_err());
    Ok(())
}

#[test]
fn a_1280x960_conversion_takes_seconds() -> TestResult {
    // The bundled lens scaled so that its 185° circle fills a 1280x960 frame's height.
    let src = omniwarp::workloads::camera(ModelKind::Ocamcalib, 1280, 960)?;
    let within_60 = FitOptions {
        max_angle_deg: Some(60.0),
        ..FitOptions::default()
    };
    for model in [
        ModelKind::Kb4,
        ModelKind::Ds,
        ModelKind::Eucm,
        ModelKind::Ucm,
        ModelKind::Mei,
        ModelKind::Fov,
        ModelKind::Radtan,
        ModelKind::Ocamcalib,
    ] {
        let opts = if model == ModelKind::Radtan {
            &within_60
        } else {
            &FitOptions::default()
        };
        let (f, secs) = timed_fit("1280x960 185° lens", &src, model, opts)?;
        assert!(secs < MAX_FIT_SECONDS, "{model}: {secs} s");
        assert!(f.report.rms_px < 2.0, "{model}: {:?}", f.report);
    }
    Ok(())
}

#[test]
fn a_target_whose_field_ends_inside_the_lens_is_refused() -> TestResult {
    // d'(theta) = 1 - 0.3 theta^2 vanishes at 104.6°: short of the 224° lens' 112.4°.
    let short = Camera::new(LensParams::Kb4(Kb4 {
        width: 1400,
        height: 1400,
        fx: 300.0,
        fy: 300.0,
        cx: 699.5,
        cy: 699.5,
        k: [-0.1, 0.0, 0.0, 0.0],
    }))?;
    let msg = evaluate(&wide(), &short, None, &FitOptions::default())
        .expect_err("kb4 ends at 104.6°")
        .to_string();
    println!("refused: {msg}");
    assert!(msg.contains("104.6") && msg.contains("112.3"), "{msg}");
    // Within its field it is evaluated.
    let opts = FitOptions {
        max_angle_deg: Some(60.0),
        ..FitOptions::default()
    };
    assert!(evaluate(&wide(), &short, None, &opts)?.max_angle_deg <= 60.0);
    // At 100° the rays project, but the source pixels lie past the short lens' image.
    let opts = FitOptions {
        max_angle_deg: Some(100.0),
        ..FitOptions::default()
    };
    let msg = evaluate(&wide(), &short, None, &opts)
        .expect_err("no ray at the source pixels")
        .to_string();
    println!("refused: {msg}");
    assert!(msg.contains("no ray at the source pixel"), "{msg}");
    Ok(())
}

#[test]
fn bad_options_are_errors() {
    let src = matsuren();
    for opts in [
        FitOptions {
            max_angle_deg: Some(0.0),
            ..FitOptions::default()
        },
        FitOptions {
            width: Some(800),
            height: Some(700),
            ..FitOptions::default()
        },
        FitOptions {
            degree: Some(1),
            ..FitOptions::default()
        },
    ] {
        let e = fit(&src, ModelKind::Ocamcalib, &opts).err();
        println!("{opts:?}: {e:?}");
        assert!(e.is_some());
    }
}
