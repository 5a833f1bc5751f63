//! `rig`: a multi-camera rig's images composed into a bird's-eye view or a surround panorama.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use omniwarp::image::{Interp, SampleOptions};
use omniwarp::rig::{
    Birdseye, BirdseyeSpec, OutputSurface, Rig, RigOptions, SurfaceKind, Surround,
    SurroundProjection, SurroundSpec,
};
use omniwarp::Projection;

use crate::warp::{choice, parse_size, Size};
use crate::{open_backend, usage};
use omniwarp::EngineChoice;

#[derive(Debug, Args)]
pub struct RigArgs {
    /// The rig file (TOML: cameras, calibrations, poses, outputs; see README, Rigs).
    #[arg(long, value_name = "FILE")]
    rig: PathBuf,
    /// One image per camera, in the rig file's camera order.
    #[arg(value_name = "IMAGES", required = true)]
    images: Vec<PathBuf>,
    /// The output image (PNG, JPEG or TIFF by extension).
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// What to render: birdseye (the ground plane seen from above) or surround (a 360°
    /// panorama around a point of the vehicle); default: birdseye, or surround when the file
    /// has only a [surround].
    #[arg(long = "view", value_name = "KIND", value_parser = choice::<SurfaceKind>())]
    kind: Option<SurfaceKind>,
    /// Output size WxH (keeps the extent: bird's-eye pixels need not be square).
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    size: Option<Size>,
    /// Bird's-eye: forward extent MIN,MAX (metres).
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    x: Option<String>,
    /// Bird's-eye: lateral extent MIN,MAX (metres, left > 0).
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    y: Option<String>,
    /// Bird's-eye: the ground plane's height in the vehicle frame (metres).
    #[arg(long, value_name = "Z", allow_hyphen_values = true)]
    z: Option<f64>,
    /// Bird's-eye: pixels per metre (instead of --size).
    #[arg(long, value_name = "N")]
    ppm: Option<f64>,
    /// Surround: equirect (azimuth x elevation on a sphere) or cylindrical (azimuth x height on
    /// a vertical cylinder).
    #[arg(long, value_parser = choice::<SurroundProjection>())]
    projection: Option<SurroundProjection>,
    /// Surround: the projection surface's radius (metres).
    #[arg(long, value_name = "R")]
    radius: Option<f64>,
    /// Surround: its centre X,Y,Z in the vehicle frame (metres).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    centre: Option<String>,
    /// Surround: azimuth range MIN,MAX (degrees, 0 = forward, > 0 right).
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    lon: Option<String>,
    /// Surround: elevation range MIN,MAX (degrees).
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    lat: Option<String>,
    /// world2cam method: invpol (the toolbox's inverse polynomial) or exact, for the OCamCalib
    /// cameras; invpol is refused when the rig has a camera of another model (they project
    /// exactly). Default: invpol for the OCamCalib cameras, the others exactly.
    #[arg(long, value_parser = choice::<Projection>())]
    method: Option<Projection>,
    /// Interpolation.
    #[arg(long, value_parser = choice::<Interp>(), default_value_t)]
    interp: Interp,
    /// Value of output pixels no camera sees, in the images' units (one value or one per channel).
    #[arg(long, value_name = "V", default_value = "0")]
    fill: String,
    /// Also write a mask: 255 where some camera sees the output pixel.
    #[arg(long, value_name = "FILE.png")]
    mask_out: Option<PathBuf>,
    /// Decode a truncated or corrupt JPEG anyway (libjpeg fills the missing part with grey),
    /// with one `warning:` line, instead of failing on it.
    #[arg(long)]
    allow_truncated: bool,
    #[arg(long, help = crate::BACKEND_HELP, value_parser = crate::warp::choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
}

/// `s` as exactly `N` comma-separated finite numbers (the view flags' parser), or a usage error.
fn numbers<const N: usize>(flag: &str, s: &str) -> anyhow::Result<[f64; N]> {
    let v = crate::viewargs::numbers(flag, s, &[N])?;
    Ok(v.try_into().unwrap_or([0.0; N]))
}

impl RigArgs {
    fn birdseye(&self, rig: &Rig) -> anyhow::Result<Birdseye> {
        let x = self.x.as_deref().map(|s| numbers("--x", s)).transpose()?;
        let y = self.y.as_deref().map(|s| numbers("--y", s)).transpose()?;
        if self.size.is_some() && self.ppm.is_some() {
            return Err(usage("give --size or --ppm, not both"));
        }
        let spec = BirdseyeSpec {
            x,
            y,
            z: self.z,
            size: self.size.map(|s| (s.width, s.height)),
            ppm: self.ppm,
        };
        Ok(spec.resolve(rig)?)
    }

    fn surround(&self, rig: &Rig) -> anyhow::Result<Surround> {
        let spec = SurroundSpec {
            projection: self.projection,
            radius: self.radius,
            centre: self
                .centre
                .as_deref()
                .map(|c| numbers("--centre", c))
                .transpose()?,
            lon_deg: self
                .lon
                .as_deref()
                .map(|l| numbers("--lon", l))
                .transpose()?,
            lat_deg: self
                .lat
                .as_deref()
                .map(|l| numbers("--lat", l))
                .transpose()?,
            size: self.size.map(|s| (s.width, s.height)),
        };
        Ok(spec.resolve(rig)?)
    }
}

pub fn run(a: RigArgs) -> anyhow::Result<()> {
    let rig = omniwarp::io::rig_toml::read(&a.rig)?;
    let spec = crate::viewargs::usage_if_spec;
    rig.check_image_count(a.images.len(), &a.rig)
        .map_err(spec)?;
    let projection = rig.projection_for(a.method).map_err(spec)?;
    let kind = a.kind.unwrap_or(rig.default_surface());
    let surround_only = a.projection.is_some()
        || a.radius.is_some()
        || a.centre.is_some()
        || a.lon.is_some()
        || a.lat.is_some();
    let birdseye_only = a.x.is_some() || a.y.is_some() || a.z.is_some() || a.ppm.is_some();
    let surface = match kind {
        SurfaceKind::Birdseye if surround_only => {
            return Err(usage(
                "--projection, --radius, --centre, --lon and --lat apply to --view surround",
            ))
        }
        SurfaceKind::Surround if birdseye_only => {
            return Err(usage("--x, --y, --z and --ppm apply to --view birdseye"))
        }
        SurfaceKind::Birdseye => OutputSurface::Birdseye(a.birdseye(&rig)?),
        SurfaceKind::Surround => OutputSurface::Surround(a.surround(&rig)?),
    };
    let fill = omniwarp::image::parse_fill(&a.fill).map_err(spec)?;
    {
        let mut outs: Vec<(&std::path::Path, &str)> = vec![(&a.output, "output")];
        if let Some(m) = &a.mask_out {
            outs.push((m, "--mask-out"));
        }
        let mut ins: Vec<(&std::path::Path, &str)> = vec![(&a.rig, "rig file")];
        ins.extend(a.images.iter().map(|i| (i.as_path(), "input image")));
        omniwarp::io::outputs::check_outputs(&outs, &ins)?;
    }
    let images = a
        .images
        .iter()
        .map(|p| {
            crate::warp::read_image(p, &crate::warp::read_options(a.allow_truncated))
                .map(|d| d.image)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let opts = RigOptions {
        projection,
        sample: SampleOptions {
            interp: a.interp,
            fill,
            ..Default::default()
        },
    };
    let opened = open_backend(a.backend)?;
    let out = opened
        .render_rig(&rig, &surface, &images, &opts)
        .with_context(|| format!("rendering {}", a.rig.display()))?;
    let mut staged = omniwarp::io::outputs::Staged::new();
    let encode = |img: &omniwarp::ImageBuf, path: &std::path::Path| {
        omniwarp::io::image::encode_for_path(img, path, omniwarp::io::image::FileLayout::AsIs)
    };
    staged.add(&a.output, &encode(&out.image, &a.output)?)?;
    if let Some(path) = &a.mask_out {
        staged.add(path, &encode(&out.mask()?, path)?)?;
    }
    Ok(staged.commit()?)
}
