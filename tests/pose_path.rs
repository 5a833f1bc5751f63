//! Pose paths: keyframes are returned exactly at their timestamps, midpoints lie on the
//! geodesic, the path clamps outside its range, the CSV columns follow the CLI's conventions,
//! and bad CSVs are rejected with file:line.

use glam::DVec3;
use omniwarp::realtime::{frame_time, Keyframe, PosePath};
use omniwarp::view::{ocam_from_flu, rotation_from_rotvec, rotation_from_ypr};
use omniwarp::{SE3, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Geodesic checks: a few ulps of the angles involved (exp / log of angles up to ~2 rad).
const GEODESIC_TOL: f64 = 1e-12;

fn deg(v: f64) -> f64 {
    v.to_radians()
}

const YPR_CSV: &str = "\
# a pan and tilt
t, yaw, pitch, roll
0.0, 40, -5, 0

0.5, 10, 0, 3
2.0, -60, 20, -10
";

#[test]
fn ypr_keyframes_are_returned_exactly() -> TestResult {
    let path = omniwarp::io::pose_csv::parse_str(YPR_CSV, "pan.csv")?;
    assert_eq!(path.keyframe_count(), 3);
    assert_eq!(path.time_range(), Some((0.0, 2.0)));
    for (t, y, p, r) in [
        (0.0, 40.0, -5.0, 0.0),
        (0.5, 10.0, 0.0, 3.0),
        (2.0, -60.0, 20.0, -10.0),
    ] {
        let want = rotation_from_ypr(deg(y), deg(p), deg(r));
        assert_eq!(path.rotation_at(t), want, "keyframe at {t} s");
        assert_eq!(path.pose_at(t), SE3::new(want, DVec3::ZERO));
    }
    Ok(())
}

#[test]
fn rotvec_and_se3_keyframes_are_returned_exactly() -> TestResult {
    let rv =
        omniwarp::io::pose_csv::parse_str("t,rx,ry,rz\n1,0.1,0.2,-0.3\n3,0,1.5,0\n", "rv.csv")?;
    assert_eq!(
        rv.rotation_at(1.0),
        rotation_from_rotvec(DVec3::new(0.1, 0.2, -0.3))
    );
    assert_eq!(
        rv.rotation_at(3.0),
        rotation_from_rotvec(DVec3::new(0.0, 1.5, 0.0))
    );
    let se3 = omniwarp::io::pose_csv::parse_str(
        "t,rx,ry,rz,tx,ty,tz\n0,0,0,0.5,1,2,3\n4,0.3,0,0,-1,0,0.5\n",
        "se3.csv",
    )?;
    let flu = ocam_from_flu();
    let k1 = SE3::new(
        rotation_from_rotvec(DVec3::new(0.3, 0.0, 0.0)),
        flu.act(DVec3::new(-1.0, 0.0, 0.5)),
    );
    assert_eq!(se3.pose_at(4.0), k1);
    assert_eq!(se3.rotation_at(4.0), k1.rotation);
    assert_eq!(
        se3.pose_at(0.0).translation,
        flu.act(DVec3::new(1.0, 2.0, 3.0))
    );
    Ok(())
}

#[test]
fn midpoints_lie_on_the_geodesic() -> TestResult {
    let path = omniwarp::io::pose_csv::parse_str(YPR_CSV, "pan.csv")?;
    let (a, b) = (path.rotation_at(0.5), path.rotation_at(2.0));
    let whole = a.angle_to(&b);
    assert!(whole > 0.5, "a real turn: {whole}");
    for s in [0.25, 0.5, 0.9] {
        let m = path.rotation_at(0.5 + 1.5 * s);
        // On the geodesic: the angles from both ends add up to the whole, in proportion s.
        let (da, db) = (a.angle_to(&m), m.angle_to(&b));
        assert!(
            (da - s * whole).abs() < GEODESIC_TOL,
            "s {s}: {da} vs {}",
            s * whole
        );
        assert!((db - (1.0 - s) * whole).abs() < GEODESIC_TOL, "s {s}: {db}");
    }
    let se3 = PosePath::from_poses(vec![
        Keyframe {
            t: 0.0,
            value: SE3::new(
                SO3::exp(DVec3::new(0.2, -0.4, 0.1)),
                DVec3::new(1.0, 0.0, 0.0),
            ),
        },
        Keyframe {
            t: 2.0,
            value: SE3::new(
                SO3::exp(DVec3::new(-0.5, 0.9, 0.3)),
                DVec3::new(0.0, 3.0, -1.0),
            ),
        },
    ])?;
    let (p, q, m) = (se3.pose_at(0.0), se3.pose_at(2.0), se3.pose_at(1.0));
    // The geodesic midpoint splits the motion into two equal halves: p⁻¹ m = m⁻¹ q.
    let (h1, h2) = (p.inverse() * m, m.inverse() * q);
    assert!(
        h1.rotation.angle_to(&h2.rotation) < GEODESIC_TOL,
        "{h1:?} vs {h2:?}"
    );
    assert!(
        (h1.translation - h2.translation).length() < GEODESIC_TOL,
        "{h1:?} vs {h2:?}"
    );
    Ok(())
}

#[test]
fn outside_the_keyframes_the_path_holds_the_ends() -> TestResult {
    let path = omniwarp::io::pose_csv::parse_str(YPR_CSV, "pan.csv")?;
    assert_eq!(path.rotation_at(-3.0), path.rotation_at(0.0));
    assert_eq!(path.rotation_at(100.0), path.rotation_at(2.0));
    assert_eq!(path.rotation_at(f64::NAN), path.rotation_at(0.0));
    let one = PosePath::constant(rotation_from_ypr(0.3, 0.0, 0.0));
    assert_eq!(one.rotation_at(7.0), rotation_from_ypr(0.3, 0.0, 0.0));
    Ok(())
}

#[test]
fn a_pan_rate_adds_to_the_yaw() -> TestResult {
    let path = PosePath::pan_rate(12.0)?;
    assert_eq!(path.time_range(), None);
    // Frame 15 at 30 fps is 0.5 s: 6° of pan.
    let t = frame_time(15, 30.0);
    assert_eq!(t, 0.5);
    let r = path.rotation_at(t);
    assert!(r.angle_to(&rotation_from_ypr(deg(6.0), 0.0, 0.0)) < GEODESIC_TOL);
    // Before a fixed yaw / pitch / roll (the stream's composition), it pans about the vertical.
    let base = rotation_from_ypr(deg(20.0), deg(10.0), deg(5.0));
    let want = rotation_from_ypr(deg(26.0), deg(10.0), deg(5.0));
    assert!((r * base).angle_to(&want) < GEODESIC_TOL);
    assert!(PosePath::pan_rate(f64::INFINITY).is_err());
    Ok(())
}

#[test]
fn bad_csvs_are_rejected_with_file_and_line() -> TestResult {
    let cases = [
        ("", "bad.csv: empty"),
        ("# only a comment\n", "bad.csv: empty"),
        ("t,yaw,pitch\n0,1,2\n", "bad.csv:1: header"),
        ("t,yaw,pitch,roll\n", "bad.csv:1: a header but no keyframes"),
        (
            "t,yaw,pitch,roll\n0,1,2,3\n1,2,3\n",
            "bad.csv:3: 3 fields, expected 4",
        ),
        (
            "t,rx,ry,rz\n0,0,x,0\n",
            "bad.csv:2: ry = \"x\" is not a finite number",
        ),
        ("t,rx,ry,rz\n0,0,inf,0\n", "bad.csv:2: ry"),
        (
            "t,yaw,pitch,roll\n0,1,2,3\n\n0,1,2,3\n",
            "bad.csv:4: time 0 s is not after line 2",
        ),
        (
            "t,yaw,pitch,roll\n1,1,2,3\n0.5,1,2,3\n",
            "bad.csv:3: time 0.5 s",
        ),
        (
            "t,rx,ry,rz,tx,ty,tz\n0,0,0,0,1,2\n",
            "bad.csv:2: 6 fields, expected 7",
        ),
    ];
    for (text, want) in cases {
        match omniwarp::io::pose_csv::parse_str(text, "bad.csv") {
            Ok(p) => panic!("{text:?} was accepted: {p:?}"),
            Err(e) => assert!(
                e.to_string().starts_with(want),
                "{text:?}: {e} (want {want})"
            ),
        }
    }
    let e = omniwarp::io::pose_csv::read("/nonexistent/path.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/path.csv"), "{e}");
    let unsorted = PosePath::from_rotations(vec![
        Keyframe {
            t: 1.0,
            value: SO3::identity(),
        },
        Keyframe {
            t: 1.0,
            value: SO3::identity(),
        },
    ]);
    assert!(unsorted.is_err());
    assert!(PosePath::from_poses(vec![]).is_err());
    Ok(())
}
