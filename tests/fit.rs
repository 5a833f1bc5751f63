//! New camera matrix strategies: `Fit::Valid` leaves no empty pixel, `Fit::All` loses no pixel
//! the lens sees (within the angle cap), and both are tight.

use glam::DVec2;
use omniwarp::fit::{fit_view, Fit, FitKind, MAX_FIT_ALL_ANGLE_DEG, MAX_VALID_PERSPECTIVE_FOV_DEG};
use omniwarp::view::rotation_from_ypr;
use omniwarp::Camera;
use omniwarp::{Projection, View, ViewKind, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Tightness: 1% more field of view (Valid) or 1% less (All) must break the property.
const TIGHTNESS: f64 = 1.01;

fn empty_pixels(model: &Camera, view: &View) -> Result<u64, omniwarp::Error> {
    let lut = omniwarp::reference::lut_f64(model, view, Projection::Exact)?;
    let (w, h) = (model.width() as f64 - 1.0, model.height() as f64 - 1.0);
    Ok(lut
        .iter()
        .filter(|p| !p.is_some_and(|p| p.x >= 0.0 && p.y >= 0.0 && p.x <= w && p.y <= h))
        .count() as u64)
}

/// Fisheye pixels whose ray is within the cap of the view and that
/// land outside the output.
fn lost_pixels(model: &Camera, view: &View) -> u64 {
    let rinv = view.rotation.inverse();
    let cap = MAX_FIT_ALL_ANGLE_DEG.to_radians();
    let mut lost = 0;
    for r in 0..model.height() {
        for c in 0..model.width() {
            let Some(o) = model.cam2world(r as f64, c as f64).map(|ray| rinv.act(ray)) else {
                continue;
            };
            let cv = glam::DVec3::new(o.y, o.x, -o.z);
            let p = match view.kind {
                ViewKind::Pinhole(k) => {
                    if !(cv.z > 0.0 && cv.x.hypot(cv.y).atan2(cv.z) < cap) {
                        continue;
                    }
                    k.project(cv).unwrap_or(DVec2::splat(f64::INFINITY))
                }
                ViewKind::Cylindrical { fx, fy, cx, cy } => {
                    if cv.y.atan2(cv.x.hypot(cv.z)).abs() >= cap {
                        continue;
                    }
                    DVec2::new(
                        fx * cv.x.atan2(cv.z) + cx,
                        fy * cv.y / cv.x.hypot(cv.z) + cy,
                    )
                }
                _ => unreachable!("only fitted kinds"),
            };
            let (w, h) = (view.width as f64, view.height as f64);
            if !(p.x >= -0.5 && p.y >= -0.5 && p.x <= w - 0.5 && p.y <= h - 0.5) {
                lost += 1;
            }
        }
    }
    lost
}

fn scaled(view: &View, s: f64) -> View {
    let kind = match view.kind.clone() {
        ViewKind::Pinhole(k) => ViewKind::Pinhole(omniwarp::Pinhole {
            fx: k.fx * s,
            fy: k.fy * s,
            ..k
        }),
        ViewKind::Cylindrical { fx, fy, cx, cy } => ViewKind::Cylindrical {
            fx: fx * s,
            fy: fy * s,
            cx,
            cy,
        },
        other => other,
    };
    View {
        kind,
        ..view.clone()
    }
}

#[test]
fn valid_has_no_empty_pixel_and_all_loses_none() -> TestResult {
    let model = Camera::from(omniwarp::assets::sample_model().scaled(0.25, 400, 400)?);
    for kind in [FitKind::Perspective, FitKind::Cylindrical] {
        for rotation in [SO3::identity(), rotation_from_ypr(0.4, -0.3, 0.1)] {
            let valid = fit_view(&model, kind, Fit::Valid, 320, 240, rotation)?;
            let empty = empty_pixels(&model, &valid)?;
            assert_eq!(empty, 0, "{kind:?} Valid: {empty} empty pixels");
            // Unless the view is already as wide as a view of its kind can be.
            let at_limit = match valid.kind {
                ViewKind::Pinhole(k) => {
                    let widest = 160.0 / (MAX_VALID_PERSPECTIVE_FOV_DEG / 2.0).to_radians().tan();
                    (k.fx - widest).abs() < 1e-9 * widest
                }
                _ => false,
            };
            let wider = empty_pixels(&model, &scaled(&valid, 1.0 / TIGHTNESS))?;
            assert!(
                at_limit || wider > 0,
                "{kind:?} Valid is not the widest: 1% wider is still full"
            );
            let all = fit_view(&model, kind, Fit::All, 320, 240, rotation)?;
            let lost = lost_pixels(&model, &all);
            assert_eq!(lost, 0, "{kind:?} All: {lost} visible pixels fall outside");
            let narrower = lost_pixels(&model, &scaled(&all, TIGHTNESS));
            assert!(
                narrower > 0,
                "{kind:?} All is not the narrowest: 1% narrower loses nothing"
            );
            let f = |v: &View| match v.kind {
                ViewKind::Pinhole(k) => k.fx,
                ViewKind::Cylindrical { fx, .. } => fx,
                _ => f64::NAN,
            };
            let half = fit_view(&model, kind, Fit::Balance(0.5), 320, 240, rotation)?;
            assert!((f(&half) - 0.5 * (f(&valid) + f(&all))).abs() < 1e-9 * f(&valid));
            println!(
                "{kind:?}: focal valid {:.2} px, all {:.2} px, balance 0.5 {:.2} px",
                f(&valid),
                f(&all),
                f(&half)
            );
        }
    }
    assert!(fit_view(
        &model,
        FitKind::Perspective,
        Fit::Balance(1.5),
        32,
        24,
        SO3::identity()
    )
    .is_err());
    Ok(())
}

#[test]
fn a_view_looking_where_the_lens_cannot_see_is_an_error() -> TestResult {
    let model = Camera::from(omniwarp::assets::sample_model().scaled(0.25, 400, 400)?);
    let backwards = rotation_from_ypr(std::f64::consts::PI, 0.0, 0.0);
    let err = fit_view(&model, FitKind::Perspective, Fit::Valid, 64, 48, backwards).unwrap_err();
    assert!(
        err.to_string().contains("outside what the lens sees"),
        "{err}"
    );
    Ok(())
}
