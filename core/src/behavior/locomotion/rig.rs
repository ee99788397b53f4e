//! The character as the walker moves it ([`Rig`]): its hips, left ankle, facing, size and an
//! identity retargeter for foot plants, with forward kinematics of the hips ([`Fk`]).

use glam::{Mat4, Quat, Vec3};

use super::{LocomotionError, heading_of, yaw};
use crate::{
    frame::CoordinateFrame,
    mapping::{JointMap, bone},
    math::Transform,
    retarget::{RetargetOptions, Retargeter, world_fk, world_from_model},
    skeleton::Skeleton,
};

/// An adult's leg (hip to ankle, metres): the size the walker's distances and accelerations
/// are set for.
pub(super) const REFERENCE_LEG: f32 = 0.85;

/// A character as the walker moves it.
#[derive(Clone, Debug)]
pub struct Rig {
    pub(super) rot: Quat,
    pub(super) scale: f32,
    pub(super) hips: usize,
    /// World rotation of the hips' parent at rest, and the inverse of its rest model transform.
    pub(super) hips_parent_world: Quat,
    pub(super) hips_parent_model_inv: Mat4,
    pub(super) left_ankle: usize,
    /// The rest facing in the hips' own frame.
    pub(super) hips_forward: Vec3,
    /// Facing at rest (yaw, radians; 0 is +Z).
    pub(super) rest_heading: f32,
    pub(super) leg_length: f32,
    pub(super) identity: Retargeter,
}

impl Rig {
    /// Prepares a mapped character.
    ///
    /// # Errors
    /// Hips, legs or feet are not mapped.
    pub fn new(skeleton: &Skeleton, frame: &CoordinateFrame, map: &JointMap) -> Result<Self, LocomotionError> {
        let get = |name: &'static str| bone(name).and_then(|b| map.get(b)).ok_or(LocomotionError::Missing(name));
        let hips = get("hips")?;
        let left_ankle = get("leftFoot")?;
        let (lu, ru) = (get("leftUpperLeg")?, get("rightUpperLeg")?);
        let identity = Retargeter::new((skeleton, frame, map), (skeleton, frame, map), RetargetOptions::default())
            .map_err(|e| LocomotionError::Rig(e.to_string()))?;
        let rot = world_from_model(frame);
        let scale = frame.metres_per_unit;
        let n = skeleton.len();
        let (mut r, mut p, mut s) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
        world_fk(skeleton, skeleton.rest_local(), rot, scale, &mut r, &mut p, &mut s);
        let model = skeleton.rest_model();
        let (hips_parent_world, hips_parent_model_inv) =
            skeleton.parent(hips).map_or((rot, Mat4::IDENTITY), |q| (r[q], model[q].inverse()));
        let left = Vec3::new(p[lu].x - p[ru].x, 0.0, p[lu].z - p[ru].z).normalize_or(Vec3::X);
        let forward = left.cross(Vec3::Y);
        let (_, leg_length) = identity.leg_lengths();
        Ok(Self {
            rot,
            scale,
            hips,
            hips_forward: r[hips].inverse() * forward,
            hips_parent_world,
            hips_parent_model_inv,
            left_ankle,
            rest_heading: heading_of(forward),
            leg_length,
            identity,
        })
    }

    /// Leg length (hip to ankle, metres).
    #[must_use]
    pub fn leg_length(&self) -> f32 {
        self.leg_length
    }

    /// How big the character is against an adult (its leg length over an adult's): the scale
    /// of its walks.
    #[must_use]
    pub fn size(&self) -> f32 {
        self.leg_length / REFERENCE_LEG
    }

    /// Facing at rest, radians about +Y from +Z.
    #[must_use]
    pub fn rest_heading(&self) -> f32 {
        self.rest_heading
    }

    /// Where a pose stands: the floor point under its hips (world, y = 0) and its facing (yaw,
    /// radians from +Z).
    #[must_use]
    pub fn placement(&self, skeleton: &Skeleton, pose: &[Transform]) -> (Vec3, f32) {
        let mut fk = Fk::new(skeleton.len());
        let (p, q) = self.hips_world(skeleton, pose, &mut fk);
        (Vec3::new(p.x, 0.0, p.z), heading_of(q * self.hips_forward))
    }

    /// Moves a pose over the floor: turned by `turn` (yaw, radians) about `from` and carried to
    /// `to` (both floor points).
    pub fn relocate(&self, skeleton: &Skeleton, pose: &mut [Transform], from: Vec3, to: Vec3, turn: f32) {
        let mut fk = Fk::new(skeleton.len());
        let (p, q) = self.hips_world(skeleton, pose, &mut fk);
        let d = yaw(turn) * Vec3::new(p.x - from.x, 0.0, p.z - from.z);
        self.set_hips(pose, Vec3::new(to.x + d.x, p.y, to.z + d.z), yaw(turn) * q);
    }

    /// World hips position and rotation of a pose.
    pub(super) fn hips_world(&self, skeleton: &Skeleton, pose: &[Transform], s: &mut Fk) -> (Vec3, Quat) {
        world_fk(skeleton, pose, self.rot, self.scale, &mut s.rot, &mut s.pos, &mut s.scl);
        (s.pos[self.hips], s.rot[self.hips])
    }

    /// Writes a world hips position and rotation into a pose.
    pub(super) fn set_hips(&self, pose: &mut [Transform], pos: Vec3, rot: Quat) {
        if let Some(h) = pose.get_mut(self.hips) {
            h.rotation = (self.hips_parent_world.inverse() * rot).normalize();
            h.translation = self.hips_parent_model_inv.transform_point3(self.rot.inverse() * pos / self.scale);
        }
    }
}

/// Forward-kinematics scratch: world rotations, positions and scales per joint.
pub(super) struct Fk {
    pub(super) rot: Vec<Quat>,
    pub(super) pos: Vec<Vec3>,
    pub(super) scl: Vec<f32>,
}

impl Fk {
    /// Scratch for `n` joints.
    pub(super) fn new(n: usize) -> Self {
        Self { rot: vec![Quat::IDENTITY; n], pos: vec![Vec3::ZERO; n], scl: vec![1.0; n] }
    }
}
