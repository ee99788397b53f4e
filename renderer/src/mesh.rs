//! Skinned meshes: vertex data uploaded once per mesh ([`crate::RenderContext::upload_mesh`]),
//! then drawn each frame with that frame's skinning matrices (world from bind pose, one per
//! joint the vertices name). The renderer knows nothing of skins or skeletons: the caller gives
//! plain arrays.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};

/// One vertex. Keep in sync with `struct Vertex` in `mesh.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct MeshVertexGpu {
    /// Bind-pose position (the space the skinning matrices map from).
    pub position: [f32; 3],
    /// Bind-pose normal.
    pub normal: [f32; 3],
    /// Up to four indices into the skinning matrices.
    pub joints: [u32; 4],
    /// Their weights (normalised by the shader).
    pub weights: [f32; 4],
    /// Texture coordinates of the base-colour texture.
    pub uv: [f32; 2],
}

/// Per-draw uniforms. Keep in sync with `struct MeshUniform` in `mesh.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct MeshUniformGpu {
    /// Base colour (display values).
    pub color: [f32; 4],
    /// Direction toward the light (world), w unused.
    pub light_dir: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<MeshVertexGpu>() == 64);
const _: () = assert!(std::mem::size_of::<MeshUniformGpu>() == 32);

/// A triangle list to upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertices.
    pub vertices: Vec<MeshVertexGpu>,
    /// Triangle indices.
    pub indices: Vec<u32>,
    /// Base colour (display values).
    pub color: [f32; 4],
    /// Base-colour texture: width, height and RGBA8 pixels (display values), rows top first.
    pub texture: Option<(u32, u32, Vec<u8>)>,
}

/// A mesh on the GPU.
#[derive(Debug)]
pub struct GpuMesh {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) index_count: u32,
    pub(crate) color: [f32; 4],
    pub(crate) texture: wgpu::TextureView,
    pub(crate) sampler: wgpu::Sampler,
}

/// One mesh drawn in a view with this frame's skinning matrices (column-major 4x4).
#[derive(Clone, Debug)]
pub struct MeshInstance {
    /// The uploaded mesh.
    pub mesh: Arc<GpuMesh>,
    /// World-from-bind matrix per joint index the vertices use.
    pub skin: Vec<[f32; 16]>,
}

impl PartialEq for MeshInstance {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.mesh, &other.mesh) && self.skin == other.skin
    }
}
