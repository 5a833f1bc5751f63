//! Writes the bundled synthetic rig, `assets/synthetic_rig/`: four fisheye cameras (the bundled
//! 185° lens at 400 x 400) around a 4.6 m x 2 m vehicle, ~1 m high and tilted down, looking at
//! a textured ground plane (z = 0), each image rendered through the exact model (cam2world per
//! sub-pixel, 4 x 4 box filter); the rig file gives the four poses in four of its formats.
//!
//! `cargo run --release --example make_synthetic_rig [OUT_DIR]` (default
//! `assets/synthetic_rig`). The scene and cameras are `tests/common/rig_scene.rs`, shared with
//! tests/rig.rs, which checks the bundle against the texture.

#[path = "../tests/common/rig_scene.rs"]
mod rig_scene;

use std::fmt::Write as _;
use std::path::PathBuf;

use glam::{DMat3, DQuat, DVec3};

fn vec3(v: DVec3) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn rows3(m: DMat3) -> String {
    let r = m.transpose();
    format!(
        "[{}, {}, {}]",
        vec3(r.x_axis),
        vec3(r.y_axis),
        vec3(r.z_axis)
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("assets/synthetic_rig"), PathBuf::from);
    std::fs::create_dir_all(&dir)?;
    let model = rig_scene::lens();
    omniwarp::io::ocamcalib::write(&model, dir.join("fisheye.txt"))?;
    let cameras = rig_scene::rig_cameras(&model);
    let scene = rig_scene::ground_scene(0.0);
    let mut toml = String::from(
        "# The bundled synthetic rig (written by `cargo run --example make_synthetic_rig`).\n\
         # Vehicle frame: x forward, y left, z up, metres. Each camera's pose in one of the\n\
         # file's formats (see README, Rigs).\n",
    );
    for (spec, cam) in rig_scene::CAMERAS.iter().zip(&cameras) {
        let png = format!("{}.png", spec.name);
        let img = rig_scene::render_camera(cam, &scene);
        omniwarp::io::image::write(&img, dir.join(&png))?;
        println!("{png}: {}x{}", img.width, img.height);
        writeln!(
            toml,
            "\n[[camera]]\nname = \"{}\"\ncalib = \"fisheye.txt\"",
            spec.name
        )?;
        writeln!(toml, "max_off_axis_deg = {:?}", rig_scene::MAX_OFF_AXIS_DEG)?;
        let (f, l, u) = spec.flu_axes();
        match spec.name {
            "front" => {
                writeln!(
                    toml,
                    "[camera.camera_to_vehicle]  # forward-left-up camera axes, yaw/pitch/roll"
                )?;
                writeln!(toml, "axes = \"flu\"\ntranslation = {}", vec3(spec.centre))?;
                writeln!(
                    toml,
                    "ypr_deg = [{:?}, {:?}, 0.0]",
                    spec.yaw_deg, spec.pitch_deg
                )?;
            }
            "left" => {
                let q = DQuat::from_mat3(&DMat3::from_cols(f, l, u));
                writeln!(
                    toml,
                    "[camera.camera_to_vehicle]  # forward-left-up camera axes, quaternion"
                )?;
                writeln!(toml, "axes = \"flu\"\ntranslation = {}", vec3(spec.centre))?;
                writeln!(
                    toml,
                    "quat_xyzw = [{:?}, {:?}, {:?}, {:?}]",
                    q.x, q.y, q.z, q.w
                )?;
            }
            "rear" => {
                // P_C = R P_V + t in OpenCV camera axes, as one 4x4 matrix.
                let r = spec.opencv_to_vehicle().transpose();
                let t = -(r * spec.centre);
                writeln!(
                    toml,
                    "[camera.vehicle_to_camera]  # OpenCV camera axes, 4x4 matrix"
                )?;
                writeln!(toml, "axes = \"opencv\"\nmatrix = [")?;
                for (row, ti) in [r.row(0), r.row(1), r.row(2)]
                    .into_iter()
                    .zip([t.x, t.y, t.z])
                {
                    writeln!(toml, "  [{:?}, {:?}, {:?}, {ti:?}],", row.x, row.y, row.z)?;
                }
                writeln!(toml, "  [0.0, 0.0, 0.0, 1.0],\n]")?;
            }
            _ => {
                writeln!(
                    toml,
                    "[camera.camera_to_vehicle]  # OCamCalib camera axes, 3x3 rotation"
                )?;
                writeln!(
                    toml,
                    "axes = \"ocamcalib\"\ntranslation = {}",
                    vec3(spec.centre)
                )?;
                writeln!(toml, "rotation = {}", rows3(spec.ocam_to_vehicle()))?;
            }
        }
    }
    toml.push_str(
        "\n[birdseye]\nz = 0.0\nx = [-6.0, 6.0]\ny = [-5.0, 5.0]\npixels_per_metre = 25.0\n\
         \n[surround]\nprojection = \"equirect\"\nradius = 10.0\nlat_deg = [-80.0, 60.0]\n\
         pixels_per_degree = 2.0\n",
    );
    std::fs::write(dir.join("rig.toml"), toml)?;
    println!("wrote {}", dir.display());
    Ok(())
}
