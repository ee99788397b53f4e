//! glTF 2.0 (`.gltf`, `.glb`), VRM 0.x/1.0 and VRMA: import and GLB export.

mod animation;
mod attributes;
mod compressed;
mod document;
mod export;
mod export_meshes;
mod import;
mod meshes;
mod morphs;
mod nodes;
mod rebind;
mod skins;
mod vrm;

use crate::skeleton::JointIndex;
use glam::Mat4;

pub use document::split_container as glb_chunks;
pub use export::{ExportError, MorphWeights, export_glb, export_glb_library, export_glb_with_morphs, glb};
pub(crate) use export::{build, push_accessor};
pub use import::import;
pub use morphs::{MorphSet, Morphs, morphs};
pub(crate) use rebind::rebind;
pub use vrm::HumanoidTable;

/// An encoded image (PNG, JPEG or WebP; KTX2 is kept but not shown) as stored in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Image name, or `image{i}`.
    pub name: String,
    /// MIME type (`image/png`, `image/jpeg`, `image/webp`), guessed from the bytes when absent.
    pub mime: String,
    /// Encoded bytes.
    pub bytes: Vec<u8>,
}

/// A skin: the joints a mesh is bound to and their inverse bind matrices.
#[derive(Clone, Debug, PartialEq)]
pub struct Skin {
    /// Skin name, or `skin{i}`.
    pub name: String,
    /// Skeleton joint of each skin joint slot.
    pub joints: Vec<JointIndex>,
    /// `joint_from_model` at bind time for each slot (identity where the file gives none).
    pub inverse_bind: Vec<Mat4>,
}

/// How a mesh follows the skeleton.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshKind {
    /// Linear-blend skinned with the given skin.
    Skinned {
        /// Index into [`crate::io::Imported::skins`].
        skin: usize,
    },
    /// Rigidly attached to a joint.
    Rigid {
        /// The joint it moves with.
        joint: JointIndex,
        /// Mesh placement in the joint's frame (rest pose).
        joint_from_mesh: Mat4,
    },
    /// Not attached to the skeleton.
    Static {
        /// Mesh placement in model space.
        model_from_mesh: Mat4,
    },
}

/// One triangle list with its material.
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    /// Vertex positions in mesh space.
    pub positions: Vec<[f32; 3]>,
    /// Vertex normals.
    pub normals: Option<Vec<[f32; 3]>>,
    /// First UV set.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Up to four skeleton joint indices per vertex (already remapped from skin slots).
    pub joints: Option<Vec<[u16; 4]>>,
    /// Weights of those joints.
    pub weights: Option<Vec<[f32; 4]>>,
    /// Triangle indices.
    pub indices: Vec<u32>,
    /// Base colour factor (linear RGBA).
    pub base_color: [f32; 4],
    /// Base colour texture, index into [`crate::io::Imported::textures`].
    pub base_color_texture: Option<usize>,
    /// Morph targets: per target, the offset of every vertex's position (empty without targets).
    pub morph_positions: Vec<Vec<[f32; 3]>>,
}

/// A mesh as placed on one node.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Node or mesh name.
    pub name: String,
    /// Skinned, rigid or static.
    pub kind: MeshKind,
    /// Triangle lists.
    pub primitives: Vec<Primitive>,
    /// The glTF mesh it shows (what morph-target binds and `weights` animations name), where the
    /// file is a glTF.
    pub gltf_mesh: Option<usize>,
    /// Names of its morph targets where the importer reads them with the mesh (FBX blend-shape
    /// channels); empty for glTF, whose document names them (`extras.targetNames`).
    pub morph_names: Vec<String>,
}

impl Mesh {
    /// Number of triangles in all primitives.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.primitives.iter().map(|p| p.indices.len() / 3).sum()
    }
}

/// The source document, kept so a character can be written back with new animations.
#[derive(Clone, Debug)]
pub struct GltfDocument {
    /// The document JSON as read.
    pub json: serde_json::Value,
    /// Data of every buffer (external and data-URI buffers resolved).
    pub buffers: Vec<Vec<u8>>,
    /// Resolved bytes and MIME type of images that were given by URI.
    pub uri_images: Vec<Option<(Vec<u8>, String)>>,
    /// glTF node of every skeleton joint.
    pub joint_nodes: Vec<usize>,
    /// `joint_from_node`: maps a node-local transform to the skeleton's joint-local transform
    /// (identity except for the root, which absorbs its non-joint ancestors).
    pub joint_pre: Vec<Mat4>,
}
