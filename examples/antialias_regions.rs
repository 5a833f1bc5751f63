//! Where issue 19's quality table's error lies: each case's squared error against the
//! supersampled truth split by the footprint's major axis s1 (<= 1, where `area` is bilinear
//! by design; 1 to 2; above 2), and the gain over bilinear of bicubic and area in each part.
//! The last column bounds what any filter can gain over bilinear while it stays bilinear where
//! s1 <= 1 (the other pixels' error taken to zero).
//!
//! `cargo run --release --example antialias_regions [SIDE]` (SIDE: the fisheye's side, 400 as
//! the test suite's table).

#[path = "../tests/common/antialias.rs"]
mod antialias;

use omniwarp::{Interp, Projection, SampleOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let side: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(400);
    let model = antialias::camera(side);
    let engine = omniwarp::Engine::Native;
    let interps = [Interp::Bilinear, Interp::Bicubic, Interp::Area];
    println!("| view | scene | pixels s1 <= 1 / 1-2 / > 2 | bilinear's error there | bicubic - bilinear (1-2, > 2) | area - bilinear (1-2, > 2) | bound with bilinear at s1 <= 1 |");
    println!("|---|---|---|---|---|---|---|");
    for tex in antialias::Texture::ALL {
        let src = antialias::source(tex, side);
        for case in antialias::cases(side) {
            let truth = antialias::truth(tex, &model, &case.view);
            let lut = engine.lut(&model, &case.view, Projection::Exact)?;
            let sv = omniwarp::footprint::singular_values(&lut);
            let mut outs = Vec::new();
            for interp in interps {
                let opts = SampleOptions {
                    interp,
                    ..Default::default()
                };
                outs.push(engine.remap(&src, &lut, &opts, None)?);
            }
            // se[part][interp], count[part]
            let (mut se, mut count) = ([[0.0f64; 3]; 3], [0usize; 3]);
            for (k, t) in truth.iter().enumerate() {
                let Some(t) = t else { continue };
                let s1 = sv[k][0];
                // (NaN, no footprint: with the bilinear pixels.)
                let part = match s1 {
                    s if s > 2.0 => 2,
                    s if s > 1.0 => 1,
                    _ => 0,
                };
                count[part] += 1;
                for (e, out) in se[part].iter_mut().zip(&outs) {
                    *e += (f64::from(out.data[k]) - t).powi(2);
                }
            }
            let total: f64 = se.iter().map(|p| p[0]).sum();
            let gain = |p: usize, i: usize| match se[p][0] > 0.0 {
                true => format!("{:+.2}", 10.0 * (se[p][0] / se[p][i]).log10()),
                false => "-".into(),
            };
            let share = |p: usize| 100.0 * se[p][0] / total;
            let bound = match se[0][0] > 0.0 {
                true => format!("{:+.2} dB", 10.0 * (total / se[0][0]).log10()),
                false => "unbounded".into(),
            };
            println!(
                "| {} | {} | {} / {} / {} | {:.0}% / {:.0}% / {:.0}% | {}, {} dB | {}, {} dB | {} |",
                case.name,
                tex.name(),
                count[0],
                count[1],
                count[2],
                share(0),
                share(1),
                share(2),
                gain(1, 1),
                gain(2, 1),
                gain(1, 2),
                gain(2, 2),
                bound
            );
        }
    }
    Ok(())
}
