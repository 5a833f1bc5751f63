//! The GPU LUT kernel against its f64 twin over every pixel, on the real 185° calibration and a
//! synthetic lens wider than 200°, for the OCamCalib sf view and rotated pinhole views.

mod common;

use common::wide_lens;
use omniwarp::Camera;

use glam::DVec2;
use omniwarp::camera::OcamModel;
use omniwarp::image::NO_SOURCE;
use omniwarp::{Pinhole, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The bound for GPU (f32) vs CPU (f64) LUTs over every pixel that has a source.
const LUT_TOL_PX: f64 = 1e-3;

/// Pixels whose ray is within this angle (rad) of the lens's field-of-view edge may be judged
/// visible by one side and not by the other (f32 vs f64 of the same boundary).
const FOV_EDGE_TOL_RAD: f64 = 1e-5;

struct Worst {
    err: f64,
    at: (u32, u32),
    gpu: [f32; 2],
    cpu: DVec2,
}

fn compare(name: &str, model: &OcamModel, view: &View, projection: Projection) -> TestResult {
    let Some(ctx) = common::gpu_engine() else {
        return Ok(());
    };
    let camera = Camera::from(model.clone());
    let gpu = ctx.lut(&camera, view, projection)?;
    let cpu = omniwarp::reference::lut_f64(&camera, view, projection)?;
    let max_off_axis = model.field_of_view().max_off_axis_deg.to_radians();
    let mut worst = Worst {
        err: 0.0,
        at: (0, 0),
        gpu: [0.0; 2],
        cpu: DVec2::ZERO,
    };
    let (mut compared, mut no_source) = (0u64, 0u64);
    let inside = |p: DVec2| {
        p.x >= -1.0 && p.y >= -1.0 && p.x <= model.width as f64 && p.y <= model.height as f64
    };
    for y in 0..view.height {
        for x in 0..view.width {
            let g = gpu.at(x, y);
            let c = cpu[(y * view.width + x) as usize];
            match c {
                Some(c) if g[0] != NO_SOURCE => {
                    if !inside(c) {
                        continue; // samples the border either way
                    }
                    compared += 1;
                    let err = DVec2::new(g[0] as f64, g[1] as f64).distance(c);
                    if err > worst.err {
                        worst = Worst {
                            err,
                            at: (x, y),
                            gpu: g,
                            cpu: c,
                        };
                    }
                }
                None if g[0] == NO_SOURCE => no_source += 1,
                _ => {
                    let ray = view
                        .ray(y as f64, x as f64)
                        .ok_or("a ray view")?
                        .normalize();
                    let off = ray.x.hypot(ray.y).atan2(-ray.z);
                    assert!(
                        (off - max_off_axis).abs() < FOV_EDGE_TOL_RAD,
                        "{name}: pixel (x {x}, y {y}) visible on one side only: GPU {g:?}, CPU {c:?}, \
                         {:.6}° off axis, lens edge {:.6}°",
                        off.to_degrees(),
                        max_off_axis.to_degrees()
                    );
                }
            }
        }
    }
    println!(
        "{name} ({projection:?}, {}x{}): worst |GPU - CPU| {:.3e} px at (x {}, y {}) (GPU {:?}, CPU {:?}); \
         {compared} pixels compared, {no_source} without source",
        view.width, view.height, worst.err, worst.at.0, worst.at.1, worst.gpu, worst.cpu
    );
    assert!(compared > 10_000, "{name}: only {compared} pixels compared");
    assert!(
        worst.err <= LUT_TOL_PX,
        "{name} ({projection:?}): pixel (x {}, y {}): GPU {:?} vs CPU {:?}: {:e} px > {LUT_TOL_PX:e}",
        worst.at.0,
        worst.at.1,
        worst.gpu,
        worst.cpu,
        worst.err
    );
    Ok(())
}

#[test]
fn sf_view_of_the_real_calibration() -> TestResult {
    let m = omniwarp::assets::sample_model();
    let view = View::perspective_sf(4.0, m.width, m.height)?;
    compare("matsuren sf=4", &m, &view, Projection::Invpol)?;
    compare("matsuren sf=4", &m, &view, Projection::Exact)
}

#[test]
fn rotated_pinhole_views_of_the_real_calibration() -> TestResult {
    let m = omniwarp::assets::sample_model();
    let k = Pinhole::from_hfov(960, 720, 100f64.to_radians())?;
    // Looking 60° to the side and down: the view reaches the 185° lens's edge.
    let view = View::pinhole(k, 960, 720)?.rotated(SO3::from_euler_zyx(0.0, 1.05, 0.2));
    compare("matsuren pinhole rotated", &m, &view, Projection::Invpol)?;
    compare("matsuren pinhole rotated", &m, &view, Projection::Exact)?;
    let skewed = Pinhole {
        skew: 3.0,
        fy: k.fy * 1.1,
        ..k
    };
    let view = View::pinhole(skewed, 960, 720)?;
    compare("matsuren pinhole skew", &m, &view, Projection::Exact)
}

#[test]
fn views_beyond_90_degrees_of_a_lens_wider_than_200() -> TestResult {
    let m = wide_lens();
    assert!(m.field_of_view().horizontal_deg > 200.0);
    let k = Pinhole::from_hfov(800, 600, 90f64.to_radians())?;
    // Looking 95° off the fisheye's axis: much of the view is behind the image plane.
    let view =
        View::pinhole(k, 800, 600)?.rotated(SO3::from_euler_zyx(0.0, 95f64.to_radians(), 0.0));
    compare("wide 224° sideways", &m, &view, Projection::Invpol)?;
    compare("wide 224° sideways", &m, &view, Projection::Exact)?;
    let view = View::perspective_sf(2.0, 1400, 1400)?;
    compare("wide 224° sf=2", &m, &view, Projection::Exact)
}

#[test]
fn the_sf_view_is_the_toolbox_lut() -> TestResult {
    // Output pixel (H/2, W/2) looks along the axis: it maps to exactly the centre.
    let m = omniwarp::assets::sample_model();
    let view = View::perspective_sf(4.0, 640, 480)?;
    let lut = omniwarp::Engine::Reference.lut(&m.clone().into(), &view, Projection::Invpol)?;
    assert_eq!(lut.at(320, 240), [m.yc as f32, m.xc as f32]);
    // Any other pixel: world2cam of M = (i - H/2, j - W/2, -W/sf), as (col, row).
    let p = m.world2cam(glam::DVec3::new(100.0 - 240.0, 7.0 - 320.0, -640.0 / 4.0));
    assert_eq!(lut.at(7, 100), [p.y as f32, p.x as f32]);
    Ok(())
}

#[test]
fn cylindrical_and_equirect_views() -> TestResult {
    let m = omniwarp::assets::sample_model();
    let cyl = View::cylindrical(200f64.to_radians(), Some(100f64.to_radians()), 1000, 500)?;
    compare("matsuren cylindrical 200x100°", &m, &cyl, Projection::Exact)?;
    compare(
        "matsuren cylindrical 200x100°",
        &m,
        &cyl,
        Projection::Invpol,
    )?;
    let tilted = cyl.rotated(omniwarp::view::rotation_from_ypr(0.3, -0.4, 0.1));
    compare(
        "matsuren cylindrical tilted",
        &m,
        &tilted,
        Projection::Exact,
    )?;
    // The full sphere shows what the > 180° lens covers; the rest has no source.
    let sphere = View::full_sphere(1024, 512)?;
    compare("matsuren full sphere", &m, &sphere, Projection::Exact)?;
    let wide = wide_lens();
    compare("wide 224° full sphere", &wide, &sphere, Projection::Exact)?;
    let window = View::equirect(
        (-100f64.to_radians(), 100f64.to_radians()),
        (-60f64.to_radians(), 80f64.to_radians()),
        800,
        560,
    )?;
    compare(
        "wide 224° equirect window",
        &wide,
        &window,
        Projection::Invpol,
    )
}

/// The toolbox's panoramic LUT, written out here independently of omniwarp's twin.
#[test]
fn panoramic_matches_the_toolbox_formula() -> TestResult {
    /// The bound, met by the f64 twin stored as f32 (output coordinates near 1600 are
    /// 1.2e-4 px apart in f32, so this is about the resolution of any f32 LUT).
    const PANORAMIC_TOL_PX: f64 = 1e-4;
    /// The f32 GPU kernel (angle reduced exactly in integers, portable sin/cos): measured
    /// 2.3e-4 px; the toolbox's own C code, which forms theta in float, is off by up to ~4e-4 px.
    const PANORAMIC_GPU_TOL_PX: f64 = 3e-4;
    let m = Camera::from(omniwarp::assets::sample_model());
    let (w, h, rmin, rmax) = (1200u32, 300u32, 150.0, 790.0);
    let view = View::panoramic(rmin, rmax, w, h)?;
    let cpu = omniwarp::Engine::Reference.lut(&m, &view, Projection::Invpol)?;
    let gpu = match common::gpu_engine() {
        Some(ctx) => Some(ctx.lut(&m, &view, Projection::Invpol)?),
        None => None,
    };
    let mut worst = (0.0f64, 0.0f64);
    for i in 0..h {
        for j in 0..w {
            let theta = -(j as f64) / w as f64 * 2.0 * std::f64::consts::PI;
            let rho = rmax - (rmax - rmin) / h as f64 * i as f64;
            let (mx, my) = (
                m.centre().y + rho * theta.sin(),
                m.centre().x + rho * theta.cos(),
            );
            let c = cpu.at(j, i);
            worst.0 = worst.0.max((c[0] as f64 - mx).hypot(c[1] as f64 - my));
            if let Some(g) = &gpu {
                let g = g.at(j, i);
                worst.1 = worst.1.max((g[0] as f64 - mx).hypot(g[1] as f64 - my));
            }
        }
    }
    println!(
        "panoramic vs the toolbox formula: CPU {:.2e} px, GPU {:.2e} px",
        worst.0, worst.1
    );
    assert!(
        worst.0 <= PANORAMIC_TOL_PX,
        "CPU twin off by {:e} px",
        worst.0
    );
    assert!(
        worst.1 <= PANORAMIC_GPU_TOL_PX,
        "GPU off by {:e} px",
        worst.1
    );
    Ok(())
}
