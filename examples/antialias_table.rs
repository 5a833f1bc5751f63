//! Issue 19's quality table at full size: PSNR (dB) and SSIM of nearest, bilinear, bicubic and
//! area against a supersampled ground truth (a zone plate and a checkerboard on the 1600 x 1600
//! fisheye's image plane, see tests/common/antialias.rs), on the native engine.
//!
//! `cargo run --release --example antialias_table [SIDE]` (SIDE: the fisheye's side, 1600).

#[path = "../tests/common/antialias.rs"]
mod antialias;

fn main() {
    let side: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1600);
    let model = antialias::camera(side);
    let engine = omniwarp::Engine::Native;
    let mut rows = Vec::new();
    for tex in antialias::Texture::ALL {
        let src = antialias::source(tex, side);
        for c in antialias::cases(side) {
            rows.push(antialias::measure(&engine, &model, tex, &src, &c));
        }
    }
    print!("{}", antialias::table(&rows));
}
