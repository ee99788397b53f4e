//! Skinned meshes: vertex data uploaded once per mesh ([`crate::RenderContext::upload_mesh`]),
//! then drawn each frame with that frame's skinning matrices (world from bind pose, one per
//! joint the vertices name) and morph-target weights (the targets' position offsets, uploaded
//! with the mesh, are added before skinning, in the same vertex shader). The renderer knows
//! nothing of skins, skeletons or faces: the caller gives plain arrays.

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
    /// How many skinning matrices and active morph targets this draw has (its buffers may hold
    /// more), then two unused.
    pub counts: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<MeshVertexGpu>() == 64);
const _: () = assert!(std::mem::size_of::<MeshUniformGpu>() == 48);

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
    /// Morph targets: per target, the bind-pose position offset of every vertex.
    pub morphs: Vec<Vec<[f32; 3]>>,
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
    /// Every target's offsets, target-major (`vec4` per vertex); one zero entry without targets.
    pub(crate) morphs: wgpu::Buffer,
    /// Number of vertices and of morph targets.
    pub(crate) vertex_count: u32,
    pub(crate) target_count: u32,
}

impl GpuMesh {
    /// How many morph targets it has.
    #[must_use]
    pub fn target_count(&self) -> usize {
        self.target_count as usize
    }
}

/// One mesh drawn in a view with this frame's skinning matrices (column-major 4x4).
#[derive(Clone, Debug)]
pub struct MeshInstance {
    /// The uploaded mesh.
    pub mesh: Arc<GpuMesh>,
    /// World-from-bind matrix per joint index the vertices use.
    pub skin: Vec<[f32; 16]>,
    /// Morph-target weights that are not zero: `(target, weight)`.
    pub morphs: Vec<(u32, f32)>,
}

impl PartialEq for MeshInstance {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.mesh, &other.mesh) && self.skin == other.skin && self.morphs == other.morphs
    }
}

/// One active morph target of a draw. Keep in sync with `struct Morph` in `mesh.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct MorphGpu {
    /// Offset of the target's first vertex in the mesh's morph buffer.
    pub base: u32,
    /// Its weight.
    pub weight: f32,
}
