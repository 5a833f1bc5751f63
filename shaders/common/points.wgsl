// Shared WGSL: the uniform of the per-point kernels.

struct PointsParams {
    count: u32,
    method: u32,        // world2cam only: 0 = invpol, 1 = exact
    newton_steps: u32,
    _pad0: u32,
}
