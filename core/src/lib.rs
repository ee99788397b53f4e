//! Retarget Studio core: the model of skeletons and motion, every file format, and the paper's
//! three stages (Feng et al., SmartBody 2012): joint mapping (§3), retargeting (§4) and behaviors
//! (§5), with the metrics that measure a transfer.
//!
//! Pure library: no GPU, no UI, no file paths, no threads. Importers take bytes.
//!
//! ```text
//! bytes -> io::import -> Imported { Skeleton (validated), Clip... , CoordinateFrame, meshes }
//!       -> mapping::auto_map -> JointMap (+ confidence and runner-up per bone)
//!       -> retarget::Retargeter (once per pair) -> poses per frame -> footplant
//!       -> behavior (sets, controllers, locomotion, BML) / metrics
//!       -> Clip::sample -> pose::local_to_model -> renderer / io::bvh::write / io::gltf::export_glb
//! ```

// The model: skeletons, poses, motion, units and axes, the reference humanoid.
pub mod canonical;
pub mod frame;
pub mod math;
pub mod motion;
pub mod par;
pub mod pose;
pub mod rest_pose;
pub mod skeleton;

// Every format in and out, and characters written as VRM 1.0 avatars.
pub mod avatar;
pub mod io;

// The stages: map (§3), retarget (§4), behaviors (§5), the face (what §5.4 left to artists),
// and how a transfer is measured.
pub mod behavior;
pub mod face;
pub mod mapping;
pub mod metrics;
pub mod retarget;

pub use frame::{Axis, CoordinateFrame};
pub use io::{Format, ImportError, Imported, import, import_on};
pub use math::Transform;
pub use motion::Clip;
pub use skeleton::{JointIndex, RawSkeleton, Skeleton, SkeletonError};
