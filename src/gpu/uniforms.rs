//! GPU uniform structs: `#[repr(C)]` + bytemuck, laid out exactly as the WGSL structs of the
//! same name (a test compares every size and offset with naga's layout).

use bytemuck::{Pod, Zeroable};

use crate::camera::ocam::MAX_COEFFS;
use crate::camera::InvpolChebyshev;
use crate::camera::{Camera, LensParams, Limits, ModelKind};
use crate::image::{Border, Interp, PixelFormat};
use crate::lie::SO3;
use crate::view::{Projection, View, ViewKind};

/// `CameraParams` in `shaders/common/camera.wgsl`: the source camera in f32, tagged by its
/// model ([`CameraParams::model`]). OCamCalib fills the fields up to `invpol`; the other models
/// fill `centre`, `max_off_axis` and `lens`.
///
/// `ss` is stored in a scaled variable so that every Horner step stays near 1 in f32: t = rho /
/// rho_scale (coefficient k times rho_scale^k). `invpol` is stored as its Chebyshev series in
/// the off-axis angle ([`InvpolChebyshev`]), well conditioned over the lens' angle range.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CameraParams {
    /// Distortion centre (row, col).
    pub centre: [f32; 2],
    /// 1 / (c - d e).
    pub inv_det: f32,
    /// Affine c.
    pub c: f32,
    /// Affine d.
    pub d: f32,
    /// Affine e.
    pub e: f32,
    /// Number of `ss` coefficients.
    pub n_ss: u32,
    /// Number of `invpol` coefficients.
    pub n_invpol: u32,
    /// rho_max, the scale of the `ss` variable and the lens domain's radius.
    pub rho_scale: f32,
    /// The largest off-axis angle the lens sees (radians): rays beyond have no source.
    pub max_off_axis: f32,
    /// [`InvpolChebyshev::scale`]: x = phi * invpol_scale - 1 is the Chebyshev variable.
    pub invpol_scale: f32,
    /// The model's tag ([`model_code`]; `MODEL_*` in the WGSL).
    pub model: u32,
    /// `ss[k] * rho_scale^k`, packed four to a vec4.
    pub ss: [[f32; 4]; MAX_COEFFS / 4],
    /// The Chebyshev coefficients c_k of invpol ([`InvpolChebyshev::coeffs`]), packed four to a
    /// vec4.
    pub invpol: [[f32; 4]; MAX_COEFFS / 4],
    /// Models other than OCamCalib: `[fx, fy, cx, cy]`, `[skew, max_off_axis, max_m_radius,
    /// cos max_off_axis]`, then the model's parameters and derived constants ([`lens_block`]).
    pub lens: [[f32; 4]; LENS_VEC4S],
}

/// vec4s in [`CameraParams::lens`].
pub const LENS_VEC4S: usize = 12;

/// The WGSL tag of a camera model (`MODEL_*` in `shaders/common/camera.wgsl`).
pub(crate) const fn model_code(kind: ModelKind) -> u32 {
    match kind {
        ModelKind::Ocamcalib => 0,
        ModelKind::Kb4 => 1,
        ModelKind::Radtan => 2,
        ModelKind::Mei => 3,
        ModelKind::Ucm => 4,
        ModelKind::Eucm => 5,
        ModelKind::Ds => 6,
        ModelKind::Fov => 7,
    }
}

/// `lens` of a model other than OCamCalib (the layout heads `camera.wgsl` and each
/// `shaders/models/*.wgsl`): `[fx, fy, cx, cy]`, `[skew, max_off_axis, max_m_radius,
/// cos max_off_axis]`, then per model its parameters and the constants its f32 code needs, derived here in f64.
/// Bounds that do not exist are `f32::MAX`.
fn lens_block(params: &LensParams, lim: &Limits) -> [[f32; 4]; LENS_VEC4S] {
    let big = |v: f64| {
        if v.is_finite() {
            v.min(f64::from(f32::MAX))
        } else {
            f64::from(f32::MAX)
        }
    };
    let mut out = [[0f64; 4]; LENS_VEC4S];
    let mut head = |fx: f64, fy: f64, cx: f64, cy: f64, skew: f64| {
        out[0] = [fx, fy, cx, cy];
        out[1] = [
            skew,
            lim.max_off_axis,
            big(lim.max_m_radius),
            lim.max_off_axis.cos(),
        ];
    };
    match params {
        LensParams::Ocam(_) => {}
        LensParams::Kb4(l) => {
            head(l.fx, l.fy, l.cx, l.cy, 0.0);
            out[2] = l.k;
        }
        LensParams::Radtan(l) => {
            head(l.fx, l.fy, l.cx, l.cy, l.skew);
            let k = |i: usize| l.dist.get(i).copied().unwrap_or(0.0);
            out[2] = [k(0), k(1), k(2), k(3)];
            out[3] = [k(4), k(5), k(6), k(7)];
            out[4] = [k(8), k(9), k(10), k(11)];
            let tilt = tilt_matrix(k(12), k(13));
            let inv = tilt.inverse();
            for r in 0..3 {
                out[5 + r] = [tilt.row(r).x, tilt.row(r).y, tilt.row(r).z, 0.0];
                out[8 + r] = [inv.row(r).x, inv.row(r).y, inv.row(r).z, 0.0];
            }
            let t = lim.max_off_axis;
            out[11][0] = if t < std::f64::consts::FRAC_PI_2 {
                big(t.tan().powi(2))
            } else {
                big(f64::INFINITY)
            };
        }
        LensParams::Mei(l) => {
            head(l.fx, l.fy, l.cx, l.cy, l.skew);
            out[2] = l.dist;
            let xi = l.xi;
            let lift = if xi > 1.0 {
                1.0 / (xi * xi - 1.0)
            } else {
                f64::INFINITY
            };
            let (s, c) = lim.max_off_axis.sin_cos();
            let und = if c + xi > 0.0 {
                (s / (c + xi)).powi(2)
            } else {
                f64::INFINITY
            };
            out[5] = [xi, 0.0, big(lift), big(und)];
        }
        LensParams::Ucm(l) => {
            head(l.fx, l.fy, l.cx, l.cy, 0.0);
            let a = l.alpha;
            out[2] = [a, 1.0 - 2.0 * a, 0.0, 0.0];
        }
        LensParams::Eucm(l) => {
            head(l.fx, l.fy, l.cx, l.cy, 0.0);
            let (a, b) = (l.alpha, l.beta);
            out[2] = [a, b, (2.0 * a - 1.0) * b, 0.0];
        }
        LensParams::Ds(l) => {
            head(l.fx, l.fy, l.cx, l.cy, 0.0);
            out[2] = [l.xi, l.alpha, 2.0 * l.alpha - 1.0, 0.0];
        }
        LensParams::Fov(l) => {
            head(l.fx, l.fy, l.cx, l.cy, 0.0);
            out[2] = [l.w, 2.0 * (l.w / 2.0).tan(), 0.0, 0.0];
        }
    }
    out.map(|v| v.map(|x| x as f32))
}

/// OpenCV's tilt homography (`computeTiltProjectionMatrix`) for the angles tau_x, tau_y: the
/// identity when both are 0.
pub(crate) fn tilt_matrix(tau_x: f64, tau_y: f64) -> glam::DMat3 {
    use glam::{DMat3, DVec3};
    let (sx, cx) = tau_x.sin_cos();
    let (sy, cy) = tau_y.sin_cos();
    // Row-major in OpenCV; glam takes columns.
    let rot_x = DMat3::from_cols(
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, cx, -sx),
        DVec3::new(0.0, sx, cx),
    );
    let rot_y = DMat3::from_cols(
        DVec3::new(cy, 0.0, sy),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(-sy, 0.0, cy),
    );
    let rxy = rot_y * rot_x;
    let (r02, r12, r22) = (rxy.col(2).x, rxy.col(2).y, rxy.col(2).z);
    let proj_z = DMat3::from_cols(
        DVec3::new(r22, 0.0, 0.0),
        DVec3::new(0.0, r22, 0.0),
        DVec3::new(-r02, -r12, 1.0),
    );
    proj_z * rxy
}

fn pack(coeffs: impl Iterator<Item = f64>) -> [[f32; 4]; MAX_COEFFS / 4] {
    let mut out = [[0f32; 4]; MAX_COEFFS / 4];
    for (k, v) in coeffs.take(MAX_COEFFS).enumerate() {
        out[k / 4][k % 4] = v as f32;
    }
    out
}

impl CameraParams {
    /// The f32 parameters of a lens other than OCamCalib with its limits (the `lens` block;
    /// `centre` is its principal point (row, col)).
    pub(crate) fn of_lens(params: &LensParams, lim: &Limits) -> Self {
        let lens = lens_block(params, lim);
        let kind = match params {
            LensParams::Ocam(_) => ModelKind::Ocamcalib,
            LensParams::Kb4(_) => ModelKind::Kb4,
            LensParams::Radtan(_) => ModelKind::Radtan,
            LensParams::Mei(_) => ModelKind::Mei,
            LensParams::Ucm(_) => ModelKind::Ucm,
            LensParams::Eucm(_) => ModelKind::Eucm,
            LensParams::Ds(_) => ModelKind::Ds,
            LensParams::Fov(_) => ModelKind::Fov,
        };
        CameraParams {
            centre: [lens[0][3], lens[0][2]],
            inv_det: 1.0,
            c: 1.0,
            d: 0.0,
            e: 0.0,
            n_ss: 0,
            n_invpol: 0,
            rho_scale: 1.0,
            max_off_axis: lim.max_off_axis as f32,
            invpol_scale: 1.0,
            model: model_code(kind),
            ss: [[0.0; 4]; MAX_COEFFS / 4],
            invpol: [[0.0; 4]; MAX_COEFFS / 4],
            lens,
        }
    }

    /// The f32 parameters of a camera.
    pub fn new(camera: &Camera) -> Self {
        let Some(m) = camera.ocam() else {
            return CameraParams::of_lens(&camera.params(), &camera.limits());
        };
        let rho_scale = m.max_radius().max(1.0);
        let max_off_axis = m.field_of_view().max_off_axis_deg.to_radians();
        let cheb = InvpolChebyshev::for_lens(&m.invpol, max_off_axis);
        CameraParams {
            centre: [m.xc as f32, m.yc as f32],
            inv_det: (1.0 / (m.c - m.d * m.e)) as f32,
            c: m.c as f32,
            d: m.d as f32,
            e: m.e as f32,
            n_ss: m.ss.len() as u32,
            n_invpol: cheb.coeffs.len() as u32,
            rho_scale: rho_scale as f32,
            max_off_axis: max_off_axis as f32,
            invpol_scale: cheb.scale as f32,
            model: model_code(ModelKind::Ocamcalib),
            ss: pack(m.ss.iter().zip(0..).map(|(a, k)| a * rho_scale.powi(k))),
            invpol: pack(cheb.coeffs.iter().copied()),
            lens: [[0.0; 4]; LENS_VEC4S],
        }
    }
}

/// A rotation as WGSL `mat3x3<f32>`: three columns, each padded to 16 bytes.
pub type Mat3Std140 = [[f32; 4]; 3];

/// Column-major f32 copy of a rotation for WGSL.
pub fn mat3(r: &SO3) -> Mat3Std140 {
    let m = r.matrix();
    let col = |c: glam::DVec3| [c.x as f32, c.y as f32, c.z as f32, 0.0];
    [col(m.x_axis), col(m.y_axis), col(m.z_axis)]
}

/// `UnprojectParams` in `shaders/unproject.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct UnprojectParams {
    /// Rotation applied to every ray (camera -> target frame).
    pub rotation: Mat3Std140,
    /// Width of the map (columns).
    pub width: u32,
    /// Rows in this tile.
    pub rows: u32,
    /// First image row of this tile.
    pub row0: u32,
    /// Padding.
    pub _pad: u32,
}

/// View kinds in `ViewParams.kind` (`shaders/common/view.wgsl`).
pub mod view_kind {
    /// A pinhole (the OCamCalib sf view is one too): k = (fx, fy, cx, cy), k2 = (skew, ..).
    pub const PERSPECTIVE: u32 = 0;
    /// A cylinder: k = (fx, fy, cx, cy).
    pub const CYLINDRICAL: u32 = 1;
    /// Longitude / latitude: k = (lon_min, dlon per pixel, lat_max, dlat per pixel).
    pub const EQUIRECT: u32 = 2;
    /// The toolbox's polar unwrap: k = (rmin, rmax, height, 0).
    pub const PANORAMIC: u32 = 3;
    /// Another camera's view: [`ViewParams::target_cam`](super::ViewParams::target_cam) is the target
    /// camera, its `cam2world` gives the rays.
    pub const CAMERA: u32 = 4;
}

/// `ViewParams` in `shaders/common/view.wgsl`: an output view and the projection method.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct ViewParams {
    /// Virtual camera frame -> fisheye frame.
    pub rotation: Mat3Std140,
    /// One of [`view_kind`].
    pub kind: u32,
    /// Output width.
    pub width: u32,
    /// Output rows in this tile.
    pub rows: u32,
    /// First output row of this tile.
    pub row0: u32,
    /// 0 = invpol, 1 = exact (Newton steps from the invpol guess).
    pub method: u32,
    /// Newton steps of the exact method.
    pub newton_steps: u32,
    /// Equirect: the first quarter turn j0 of [`lon_ref`](Self::lon_ref) (longitude).
    pub lon_j0: i32,
    /// Equirect: the same for [`lat_ref`](Self::lat_ref) (latitude).
    pub lat_j0: i32,
    /// The kind's parameters (see [`view_kind`]).
    pub k: [f32; 4],
    /// More of the kind's parameters (perspective: skew).
    pub k2: [f32; 4],
    /// Equirect: for the longitude a0 + t da (t = col + 0.5) and j = lon_j0 + i, the t where
    /// the angle is j pi/2, as f32 pairs (hi, lo) ([`angle_refs`]), so the GPU reduces the
    /// angle about the nearest quarter turn with small relative error.
    pub lon_ref: [[f32; 4]; ANGLE_REF_VEC4S],
    /// Equirect: the same for the latitude (t = row + 0.5).
    pub lat_ref: [[f32; 4]; ANGLE_REF_VEC4S],
    /// Camera view: the target camera, packed as the source ([`CameraParams::new`]); zero for
    /// the other kinds.
    pub target_cam: CameraParams,
}

/// vec4s of quarter-turn references per equirect angle: 6 (hi, lo) pairs, enough for a span
/// of 2 pi (5 quarter turns nearest to it) with one to spare.
pub const ANGLE_REF_VEC4S: usize = 3;

/// For the angle a0 + t da over t in [0, n]: the first quarter turn j0 (nearest to either end)
/// and, for j = j0 + i, t_i = (j pi/2 - a0) / da as (hi, lo) f32 pairs (hi + lo = t_i to
/// about 2^-48 relative): then a0 + t da - j pi/2 = ((t - hi) - lo) da, which f32 computes
/// with small relative error near every quarter turn (where sin or cos of the angle is near 0
/// and its absolute error matters).
pub(crate) fn angle_refs(a0: f64, da: f64, n: f64) -> (i32, [[f32; 4]; ANGLE_REF_VEC4S]) {
    let q = std::f64::consts::FRAC_PI_2;
    let (lo_end, hi_end) = {
        let b = a0 + n * da;
        (a0.min(b), a0.max(b))
    };
    let j0 = (lo_end / q).round();
    let mut out = [[0f32; 4]; ANGLE_REF_VEC4S];
    if da != 0.0 && da.is_finite() && j0.is_finite() {
        for i in 0..2 * ANGLE_REF_VEC4S {
            let j = j0 + i as f64;
            if j > (hi_end / q).round() + 1.0 {
                break;
            }
            let t = (j * q - a0) / da;
            let hi = t as f32;
            let lo = (t - f64::from(hi)) as f32;
            out[i / 2][2 * (i % 2)] = hi;
            out[i / 2][2 * (i % 2) + 1] = lo;
        }
    }
    (j0.clamp(-64.0, 64.0) as i32, out)
}

/// Newton steps of the GPU exact inverse from the invpol guess: invpol is within ~0.1 px, and
/// each step squares the relative error, so 3 reach f32 resolution (measured in tests).
pub const EXACT_NEWTON_STEPS: u32 = 3;

impl ViewParams {
    /// The f32 parameters of `view` for output rows `row0 .. row0 + rows`.
    pub fn new(view: &View, projection: Projection, row0: u32, rows: u32) -> Self {
        let (kind, k, k2) = match view.kind {
            ViewKind::PerspectiveSf { .. } | ViewKind::Pinhole(_) => {
                let k = view.pinhole_intrinsics().unwrap_or_default();
                (
                    view_kind::PERSPECTIVE,
                    [k.fx, k.fy, k.cx, k.cy],
                    [k.skew, 0.0],
                )
            }
            ViewKind::Cylindrical { fx, fy, cx, cy } => {
                (view_kind::CYLINDRICAL, [fx, fy, cx, cy], [0.0; 2])
            }
            ViewKind::Equirect {
                lon_min,
                lon_max,
                lat_min,
                lat_max,
            } => (
                view_kind::EQUIRECT,
                [
                    lon_min,
                    (lon_max - lon_min) / view.width as f64,
                    lat_max,
                    (lat_max - lat_min) / view.height as f64,
                ],
                [0.0; 2],
            ),
            ViewKind::Panoramic { rmin, rmax } => (
                view_kind::PANORAMIC,
                [rmin, rmax, view.height as f64, 0.0],
                [0.0; 2],
            ),
            ViewKind::Camera(_) => (view_kind::CAMERA, [0.0; 4], [0.0; 2]),
        };
        let target_cam = match &view.kind {
            ViewKind::Camera(c) => CameraParams::new(c),
            _ => CameraParams::zeroed(),
        };
        let ((lon_j0, lon_ref), (lat_j0, lat_ref)) = match view.kind {
            ViewKind::Equirect { .. } => (
                angle_refs(k[0], k[1], f64::from(view.width)),
                angle_refs(k[2], -k[3], f64::from(view.height)),
            ),
            _ => (
                (0, [[0.0; 4]; ANGLE_REF_VEC4S]),
                (0, [[0.0; 4]; ANGLE_REF_VEC4S]),
            ),
        };
        ViewParams {
            rotation: mat3(&view.rotation),
            kind,
            width: view.width,
            rows,
            row0,
            method: match projection {
                Projection::Invpol => 0,
                Projection::Exact => 1,
            },
            newton_steps: EXACT_NEWTON_STEPS,
            lon_j0,
            lat_j0,
            k: k.map(|v| v as f32),
            k2: [k2[0] as f32, k2[1] as f32, 0.0, 0.0],
            lon_ref,
            lat_ref,
            target_cam,
        }
    }
}

/// `PointsParams` in `shaders/cam2world_points.wgsl` and `shaders/world2cam_points.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PointsParams {
    /// Number of points.
    pub count: u32,
    /// world2cam: 0 = invpol, 1 = exact.
    pub method: u32,
    /// Newton steps of the exact method.
    pub newton_steps: u32,
    /// Padding.
    pub _pad0: u32,
}

/// `SampleParams` in `shaders/common/sample.wgsl`: one output tile of a sampling kernel (remap,
/// undistortion) and the source row window uploaded for it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct SampleParams {
    /// Constant border value per channel, in the format's units.
    pub fill: [f32; 4],
    /// Full source width (pixels).
    pub src_width: u32,
    /// Full source height (rows).
    pub src_height: u32,
    /// First source row in the uploaded window.
    pub src_row0: u32,
    /// Rows in the window (0: no source rows uploaded).
    pub src_rows: u32,
    /// Bytes per source row.
    pub src_stride: u32,
    /// Output width (pixels).
    pub dst_width: u32,
    /// Output rows in this tile.
    pub dst_rows: u32,
    /// First output row of this tile.
    pub dst_row0: u32,
    /// u32 words per (padded) output row in the tile buffer.
    pub dst_row_words: u32,
    /// Pixel format code (`FMT_*` in the WGSL).
    pub format: u32,
    /// Interpolation code (`INTERP_*`).
    pub interp: u32,
    /// Border code (`BORDER_*`).
    pub border: u32,
}

/// `AreaParams` in `shaders/remap_area.wgsl`: the LUT rows of a band with a one-row halo and
/// the area filter's constants ([`crate::footprint`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct AreaParams {
    /// The global LUT row of the first row in the band's LUT buffer.
    pub lut_row0: u32,
    /// The LUT's height (rows beyond it have no neighbour).
    pub lut_height: u32,
    /// The bound on the footprint's sides (source pixels).
    pub max_footprint: f32,
    /// The width of the blend from bilinear to the box mean, in s1.
    pub blend: f32,
}

/// Surface kinds in `RigParams.kind` (`shaders/common/rig.wgsl`).
pub mod surface_kind {
    /// The ground plane: k = (x_max, dx per row, y_max, dy per col), k2.x = z.
    pub const BIRDSEYE: u32 = 0;
    /// A sphere: k = (lon_min, dlon per col, lat_max, dlat per row), k2 = (centre, radius).
    pub const EQUIRECT: u32 = 1;
    /// A cylinder: k = (lon_min, dlon per col, h_max, dh per row), k2 = (centre, radius).
    pub const CYLINDRICAL: u32 = 2;
}

/// `RigParams` in `shaders/common/rig.wgsl`: one rig camera and an output surface.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RigParams {
    /// Vehicle -> camera rotation R (OCamCalib camera axes).
    pub rotation: Mat3Std140,
    /// Vehicle -> camera translation t (metres), then padding.
    pub translation: [f32; 4],
    /// One of [`surface_kind`].
    pub kind: u32,
    /// Output width.
    pub width: u32,
    /// Output rows in this tile.
    pub rows: u32,
    /// First output row of this tile.
    pub row0: u32,
    /// 0 = invpol, 1 = exact.
    pub method: u32,
    /// Newton steps of the exact method.
    pub newton_steps: u32,
    /// The camera's image width.
    pub src_width: u32,
    /// The camera's image height.
    pub src_height: u32,
    /// The surface's parameters (see [`surface_kind`]).
    pub k: [f32; 4],
    /// More of the surface's parameters.
    pub k2: [f32; 4],
    /// (feather_px, angle_power, max_off_axis, 0).
    pub blend: [f32; 4],
}

/// One rig camera over one output surface in plain numbers: what [`RigParams::new`] packs
/// (built from the rig's types by the rig-map driver).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigSetup {
    /// Vehicle -> camera rotation.
    pub rotation: SO3,
    /// Vehicle -> camera translation (metres).
    pub translation: glam::DVec3,
    /// The camera's image size.
    pub src_size: (u32, u32),
    /// One of [`surface_kind`].
    pub kind: u32,
    /// The surface's parameters (see [`surface_kind`]).
    pub k: [f64; 4],
    /// More of the surface's parameters.
    pub k2: [f64; 4],
    /// The output width.
    pub width: u32,
    /// (feather_px, angle_power, max_off_axis).
    pub blend: [f64; 3],
    /// How rays become fisheye pixels.
    pub projection: Projection,
}

impl RigParams {
    /// The f32 parameters of `setup`, for output rows `row0 .. row0 + rows`.
    pub fn new(setup: &RigSetup, row0: u32, rows: u32) -> Self {
        let t = setup.translation;
        RigParams {
            rotation: mat3(&setup.rotation),
            translation: [t.x as f32, t.y as f32, t.z as f32, 0.0],
            kind: setup.kind,
            width: setup.width,
            rows,
            row0,
            method: match setup.projection {
                Projection::Invpol => 0,
                Projection::Exact => 1,
            },
            newton_steps: EXACT_NEWTON_STEPS,
            src_width: setup.src_size.0,
            src_height: setup.src_size.1,
            k: setup.k.map(|v| v as f32),
            k2: setup.k2.map(|v| v as f32),
            blend: [
                setup.blend[0] as f32,
                setup.blend[1] as f32,
                setup.blend[2] as f32,
                0.0,
            ],
        }
    }
}

/// `FMT_*` in sample.wgsl.
pub(crate) const fn format_code(f: PixelFormat) -> u32 {
    match f {
        PixelFormat::Gray8 => 0,
        PixelFormat::Rgb8 => 1,
        PixelFormat::Rgba8 => 2,
        PixelFormat::Gray16 => 3,
        PixelFormat::Rgba16 => 4,
        PixelFormat::GrayF32 => 5,
    }
}

/// `INTERP_*` in sample.wgsl.
pub(crate) const fn interp_code(i: Interp) -> u32 {
    match i {
        Interp::Nearest => 0,
        Interp::Bilinear => 1,
        Interp::Bicubic => 2,
        Interp::Area => 3,
    }
}

/// `BORDER_*` in sample.wgsl.
pub(crate) const fn border_code(b: Border) -> u32 {
    match b {
        Border::Constant => 0,
        Border::Replicate => 1,
        Border::Reflect => 2,
        Border::Transparent => 3,
    }
}
