//! Retarget Studio core: skeletons, motion, BVH and glTF import/export.
//!
//! Pure library: no GPU, no UI, no file paths. Importers take bytes.
//!
//! ```text
//! bytes -> io::import -> Imported { Skeleton (validated), Clip... , CoordinateFrame, meshes }
//!       -> (mapping, retargeting: later modules)
//!       -> Clip::sample -> pose::local_to_model -> renderer / io::bvh::write / io::gltf::export_glb
//! ```

pub mod behavior;
pub mod canonical;
pub mod frame;
pub mod io;
pub mod mapping;
pub mod math;
pub mod metrics;
pub mod motion;
pub mod pose;
pub mod rest_pose;
pub mod retarget;
pub mod skeleton;

pub use frame::{Axis, CoordinateFrame};
pub use io::{Format, ImportError, Imported, import};
pub use math::Transform;
pub use motion::Clip;
pub use skeleton::{JointIndex, RawSkeleton, Skeleton, SkeletonError};
