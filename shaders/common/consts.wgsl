// Shared WGSL constants, first in every kernel that maps or samples.

// Marks a LUT entry / mapped coordinate with no source pixel (`NO_SOURCE` in src/image.rs).
const NO_SOURCE: f32 = -1.0e6;
