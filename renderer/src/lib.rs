//! Retarget Studio renderer (wgpu only; no egui, no core types).
//!
//! This crate grows into the skeleton, skinned-mesh, grid and trajectory renderer. So far it
//! holds the camera maths, which is pure and tested without a GPU, and the WGSL sources, which a
//! test validates with naga, also without a GPU.

pub mod camera;
pub mod shaders;

/// The wgpu this crate is built against, so dependents never pull a second version.
pub mod external {
    pub use wgpu;
}
