//! `omniwarp demo`: the main job on the bundled sample (compiled into the binary).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use omniwarp::lie::SO3;

use crate::{info::Report, open_backend, quiet_gpu_env};
use omniwarp::EngineChoice;

/// Arguments of `omniwarp demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Folder for the outputs (created if missing; files in it with the same names are replaced).
    #[arg(long, value_name = "DIR", default_value = "omniwarp-demo")]
    out_dir: PathBuf,
    #[arg(long, help = crate::BACKEND_HELP, value_parser = crate::warp::choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
}

fn ms(t: Instant) -> String {
    format!("{:.1} ms", t.elapsed().as_secs_f64() * 1e3)
}

pub fn run(a: DemoArgs) -> anyhow::Result<()> {
    quiet_gpu_env();
    let t = Instant::now();
    let model = omniwarp::io::parse_camera(omniwarp::assets::SAMPLE_CALIB, "<bundled sample>")?;
    let photo =
        omniwarp::io::image::decode_bytes(omniwarp::assets::SAMPLE_IMAGE_JPEG, "<bundled image>")?;
    println!(
        "sample           matsuren_0 (MIT, see {}/NOTICE.md), {}x{} photo",
        a.out_dir.display(),
        photo.width,
        photo.height
    );
    println!("load             {}", ms(t));

    let t = Instant::now();
    let report = Report::new(model.clone());
    report.write_text(&mut std::io::stdout().lock(), "<bundled sample>")?;
    println!("model checks     {}", ms(t));

    std::fs::create_dir_all(&a.out_dir)
        .with_context(|| format!("creating {}", a.out_dir.display()))?;
    let t = Instant::now();
    let backend = open_backend(a.backend)?;
    println!("backend          {} ({})", backend.name(), ms(t));

    // The unprojection map: the unit ray of every pixel, drawn as a normal map
    // (x, y, z) -> colour (x + 1, y + 1, z + 1) / 2.
    let t = Instant::now();
    let cpu = omniwarp::reference::unproject_map(&model, &SO3::identity())?;
    let cpu_ms = ms(t);
    let rays: Vec<[f32; 3]> = match backend.gpu_context() {
        Some(_) => {
            let t = Instant::now();
            let gpu = backend.unproject(&model, &SO3::identity())?;
            let gpu_ms = ms(t);
            let worst = gpu
                .iter()
                .zip(&cpu)
                .map(|(g, c)| (g.as_dvec3() - *c).length())
                .fold(0.0, f64::max);
            println!("unprojection     GPU {gpu_ms}, CPU twin {cpu_ms}; largest GPU-CPU ray difference {worst:.2e}");
            gpu.iter().map(|v| v.to_array()).collect()
        }
        None => {
            println!("unprojection     CPU {cpu_ms}");
            cpu.iter().map(|v| v.as_vec3().to_array()).collect()
        }
    };
    let img = image::RgbImage::from_fn(model.width(), model.height(), |x, y| {
        let r = rays[(y * model.width() + x) as usize];
        image::Rgb(r.map(|v| ((v + 1.0) * 127.5).round().clamp(0.0, 255.0) as u8))
    });
    let rays_png = a.out_dir.join("rays.png");
    img.save(&rays_png)
        .with_context(|| format!("writing {}", rays_png.display()))?;

    // The views (omniwarp::workloads::demo_views): the toolbox's own undistortion (sf = 4
    // perspective, bilinear, constant 0 border), a rotated virtual pinhole, a cylinder and the
    // full sphere.
    let views = omniwarp::workloads::demo_views(model.width(), model.height())?;
    let mut tiles = vec![];
    let mut written = vec![];
    for d in views {
        let (file, label, view, projection) = (d.file, d.label, d.view, d.projection);
        let t = Instant::now();
        let out = backend.undistort(
            &model,
            &view,
            projection,
            &photo,
            &omniwarp::SampleOptions::default(),
        )?;
        println!(
            "undistort        {label}: {}x{} ({})",
            view.width,
            view.height,
            ms(t)
        );
        let path = a.out_dir.join(format!("{file}.png"));
        omniwarp::io::image::write(&out, &path)?;
        written.push(path.display().to_string());
        tiles.push((label.to_string(), omniwarp_pictures::sheet::to_rgb8(&out)));
    }
    let t = Instant::now();
    let sheet = omniwarp_pictures::sheet::contact_sheet(&tiles, 360);
    let sheet_png = a.out_dir.join("contact_sheet.png");
    sheet
        .save(&sheet_png)
        .with_context(|| format!("writing {}", sheet_png.display()))?;
    println!("contact sheet    {} ({})", sheet_png.display(), ms(t));

    let calib_out = a.out_dir.join("calib_results.txt");
    let ocam = model
        .ocam()
        .context("the bundled sample is an OCamCalib calibration")?;
    omniwarp::io::ocamcalib::write(ocam, &calib_out)?;
    let back = omniwarp::io::read_camera(&calib_out)?;
    anyhow::ensure!(
        back == model,
        "the written calibration did not read back identically"
    );
    let json = a.out_dir.join("info.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&report.to_json("<bundled sample>"))?,
    )
    .with_context(|| format!("writing {}", json.display()))?;
    std::fs::write(a.out_dir.join("NOTICE.md"), omniwarp::assets::SAMPLE_NOTICE)?;
    println!(
        "wrote            {}, {} (unprojection map), {} (full precision, reads back identically), {}",
        written.join(", "),
        rays_png.display(),
        calib_out.display(),
        json.display()
    );
    Ok(())
}
