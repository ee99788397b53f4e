//! Unchecked skeleton data as importers produce it.

use glam::Vec3;

use crate::math::Transform;

/// One joint as read from a file; nothing about it is checked yet.
#[derive(Clone, Debug, PartialEq)]
pub struct RawJoint {
    /// Joint name as in the file.
    pub name: String,
    /// Index of the parent in [`RawSkeleton::joints`], `None` for a root.
    pub parent: Option<usize>,
    /// Rest transform local to the parent.
    pub rest: Transform,
    /// Tip offset of a leaf joint (BVH `End Site`), in the joint's local frame.
    pub end_site: Option<Vec3>,
}

impl RawJoint {
    /// A joint without an end site.
    #[must_use]
    pub fn new(name: impl Into<String>, parent: Option<usize>, rest: Transform) -> Self {
        Self { name: name.into(), parent, rest, end_site: None }
    }
}

/// Joints in any order. Turned into a [`super::Skeleton`] by [`super::Skeleton::from_raw`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawSkeleton {
    /// The joints.
    pub joints: Vec<RawJoint>,
}
