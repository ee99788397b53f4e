//! WGSL sources, embedded from the workspace `shaders/` folder.

/// Thick world-space lines (bones, trajectories), one instanced quad per segment.
pub const LINES: &str = include_str!("../../shaders/lines.wgsl");

/// Round joint markers, one instanced quad per disc.
pub const DISCS: &str = include_str!("../../shaders/discs.wgsl");

/// Linear-blend skinned meshes with simple lighting.
pub const MESH: &str = include_str!("../../shaders/mesh.wgsl");

/// Soft contact shadows on the ground.
pub const SHADOW: &str = include_str!("../../shaders/shadow.wgsl");

/// Every embedded shader with its file name (used by the naga validation test).
pub const ALL: &[(&str, &str)] =
    &[("discs.wgsl", DISCS), ("lines.wgsl", LINES), ("mesh.wgsl", MESH), ("shadow.wgsl", SHADOW)];
