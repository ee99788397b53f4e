//! Retarget Studio renderer (wgpu only; no egui, no core types).
//!
//! Draws skeletons (thick bones, round joints with per-joint colours), ground grids and thick
//! polylines (foot trajectories) into any wgpu target, or offscreen into an image; picks joints.
//! Skinned meshes are drawn with GPU linear-blend skinning (matrices in a storage buffer). The camera maths and the scene building are pure and tested without
//! a GPU; the WGSL sources are validated by naga without a GPU; pixel tests run on lavapipe.
//!
//! ```text
//! caller: positions + colours --Scene::add_*--> Scene (CPU, Pod instance data)
//! RenderContext::draw(encoder, target, &[(scene, View)])  -- one pass, a viewport per view;
//!                                                            buffers kept for the next frame
//! RenderContext::render_to_image(..) -> RgbaImage          -- headless, for tests and the CLI
//! ```

pub mod camera;
pub mod context;
mod frame;
pub mod mesh;
pub mod scene;
pub mod shaders;
pub mod timer;

pub use camera::OrbitCamera;
pub use context::{DEPTH_FORMAT, FORMAT, RenderContext, RenderError, RgbaImage};
pub use mesh::{GpuMesh, MeshData, MeshInstance, MeshVertexGpu};
pub use scene::{Scene, SkeletonStyle, View, pick};
pub use timer::{GpuTimer, TIMER_FEATURES};

/// The wgpu this crate is built against, so dependents never pull a second version.
pub mod external {
    pub use wgpu;
}
