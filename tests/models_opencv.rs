//! Every camera model's `Lens::project` against reference projections of random points:
//! OpenCV (cv2.fisheye.projectPoints for kb4, cv2.projectPoints for radtan with 5, 8, 12 and 14
//! coefficients, cv2.omnidir.projectPoints for mei) and an independent NumPy implementation of
//! basalt's ucm / eucm / ds / fov, all written by tests/fixtures/gen_models.py (run by hand;
//! the JSON files record the versions). `unproject` must invert each pixel to the point's ray.

use glam::{DVec2, DVec3};
use omniwarp::camera::{DoubleSphere, Eucm, Fov, Kb4, Lens, Mei, Radtan, Ucm};
use serde_json::Value;

/// Reference pixels agree to this (relative to |uv| / [`LARGE_PX`] where coordinates are large).
const PX_TOL: f64 = 1e-9;
/// The unprojected pixel lies on the point's ray to this (radians).
const RAY_TOL: f64 = 1e-11;

fn load(name: &str) -> Value {
    let path = format!(
        "{}/tests/fixtures/models/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

fn nums(v: &Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Pixels beyond this distance from the origin are checked relatively (points near a sphere
/// model's bound project far outside any image).
const LARGE_PX: f64 = 1e3;

/// Worst (pixel disagreement of pixels within [`LARGE_PX`], relative disagreement of the
/// others, ray angle) of `lens` over a case's points.
fn check_case<L: Lens>(lens: &L, case: &Value) -> (f64, f64, f64) {
    let lim = lens.check().expect("the fixture's lens is valid");
    let pts = case["points"].as_array().expect("points");
    let pxs = case["pixels"].as_array().expect("pixels");
    assert_eq!(pts.len(), pxs.len());
    assert!(pts.len() >= 32, "a case has too few points");
    let (mut worst_px, mut worst_rel, mut worst_ray) = (0.0f64, 0.0f64, 0.0f64);
    for (p, q) in pts.iter().zip(pxs) {
        let p = DVec3::new(
            p[0].as_f64().unwrap(),
            p[1].as_f64().unwrap(),
            p[2].as_f64().unwrap(),
        );
        let want = DVec2::new(q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
        let got = lens
            .project(&lim, p)
            .unwrap_or_else(|| panic!("{}: {p} has no pixel (reference {want})", L::NAME));
        let err = got.distance(want);
        let tol = PX_TOL * (want.length() / LARGE_PX).max(1.0);
        assert!(
            err <= tol,
            "{}: {p} -> {got}, reference {want} ({err:e} px)",
            L::NAME
        );
        if want.length() <= LARGE_PX {
            worst_px = worst_px.max(err);
        } else {
            worst_rel = worst_rel.max(err / want.length());
        }
        let ray = lens
            .unproject(&lim, want)
            .unwrap_or_else(|| panic!("{}: reference pixel {want} has no ray", L::NAME));
        let a = angle(ray, p);
        assert!(
            a <= RAY_TOL,
            "{}: {want} -> {ray}, point {p} ({a:e} rad)",
            L::NAME
        );
        assert!(
            (ray.length() - 1.0).abs() < 1e-14,
            "{}: ray {ray} not unit",
            L::NAME
        );
        worst_ray = worst_ray.max(a);
    }
    (worst_px, worst_rel, worst_ray)
}

fn size(case: &Value) -> (u32, u32) {
    (num(case, "width") as u32, num(case, "height") as u32)
}

fn run(file: &str, models: &[&str]) {
    let doc = load(file);
    let versions: Vec<String> = ["opencv", "numpy", "reference"]
        .iter()
        .filter_map(|k| doc[*k].as_str().map(|v| format!("{k} {v}")))
        .collect();
    let cases = doc["cases"].as_array().expect("cases");
    assert!(!cases.is_empty());
    for case in cases {
        let model = case["model"].as_str().expect("model");
        assert!(models.contains(&model), "{file}: unexpected model {model}");
        let pr = &case["params"];
        let (width, height) = size(case);
        let (fx, fy, cx, cy) = (num(pr, "fx"), num(pr, "fy"), num(pr, "cx"), num(pr, "cy"));
        let (worst_px, worst_rel, worst_ray) = match model {
            "kb4" => {
                let k = nums(pr, "k");
                let lens = Kb4 {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    k: [k[0], k[1], k[2], k[3]],
                };
                check_case(&lens, case)
            }
            "radtan" => {
                let lens = Radtan {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    skew: num(pr, "skew"),
                    dist: nums(pr, "dist"),
                };
                check_case(&lens, case)
            }
            "mei" => {
                let d = nums(pr, "dist");
                let lens = Mei {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    skew: num(pr, "skew"),
                    xi: num(pr, "xi"),
                    dist: [d[0], d[1], d[2], d[3]],
                };
                check_case(&lens, case)
            }
            "ucm" => check_case(
                &Ucm {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    alpha: num(pr, "alpha"),
                },
                case,
            ),
            "eucm" => check_case(
                &Eucm {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    alpha: num(pr, "alpha"),
                    beta: num(pr, "beta"),
                },
                case,
            ),
            "ds" => check_case(
                &DoubleSphere {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    xi: num(pr, "xi"),
                    alpha: num(pr, "alpha"),
                },
                case,
            ),
            "fov" => check_case(
                &Fov {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    w: num(pr, "w"),
                },
                case,
            ),
            other => panic!("{file}: unknown model {other}"),
        };
        let extra = pr.get("dist").map_or(String::new(), |d| {
            format!(" ({} coefficients)", d.as_array().map_or(0, Vec::len))
        });
        eprintln!(
            "{file} [{}] {model}{extra}: worst |project - reference| {worst_px:.3e} px \
             (relative {worst_rel:.3e} past {LARGE_PX} px), worst ray angle {worst_ray:.3e} rad",
            versions.join(", ")
        );
    }
}

#[test]
fn kb4_and_radtan_match_opencv() {
    run("opencv.json", &["kb4", "radtan"]);
}

#[test]
fn mei_matches_opencv_omnidir() {
    run("omnidir.json", &["mei"]);
}

#[test]
fn ucm_eucm_ds_fov_match_basalt_formulas() {
    run("basalt.json", &["ucm", "eucm", "ds", "fov"]);
}
