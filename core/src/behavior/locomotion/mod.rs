//! Locomotion controller (paper §5): walk a character to a point by blending its walking clips
//! by speed and turn rate, steering toward the point and stopping there, with the feet planted.
//!
//! 1. Each walking clip (already on the character's skeleton, e.g. retargeted from the behavior
//!    set) is cut to one step cycle between two touch-downs of the left foot, found from its own
//!    foot contacts; its stride (hips travel over the cycle), period, speed and turn rate are
//!    measured, and its hips are stored relative to the cycle's path (straight, or an arc for a
//!    turning clip) and its heading there. Clips whose cycle does not repeat (starts, stops) or
//!    that do not travel forward are refused.
//! 2. Per output frame the walker picks a speed (up to the requested one, slowing on a
//!    `sqrt(2 a d)` profile before the last point and while turning), turns its heading toward
//!    the next point at a bounded rate and curvature, and advances along it (distances, speeds
//!    and accelerations scaled to the character's size). Cycles are aligned by their
//!    touch-downs: the phase advances by distance over the blended stride (the time warp), the
//!    two straight clips bracketing the speed are sampled at that phase and blended joint by
//!    joint (a walk and a jog change over a short band instead), and while turning the turning
//!    clip of that side joins in by the share of its turn rate. Below the slowest clip's speed
//!    the cycle is blended into the standing pose with the phase advancing over the shorter
//!    stride that leaves, so the walker comes to rest standing.
//! 3. The whole walk then goes through foot-plant enforcement on itself ([`footplant`]):
//!    contacts found on the walk, planted feet pinned by the same IK as the retargeter, in up to
//!    three passes (the least sliding kept).
//!
//! [`walk`] reports where the walker stopped and its foot slide next to that of the clips it
//! blended, measured the same way ([`metrics`]).
//!
//! Where it lives: `rig.rs` (the character as the walker moves it), `gait.rs` (clips cut to
//! step cycles and measured: step 1), `walking.rs` (the plan, the blend and the foot plants:
//! steps 2 and 3); [`Walker`], here, holds a character's rig and gaits together.
//!
//! [`footplant`]: crate::retarget::footplant
//! [`metrics`]: crate::metrics

mod gait;
mod rig;
mod walking;

#[cfg(test)]
mod tests;

use glam::{Quat, Vec3};

pub use gait::Gait;
pub use rig::Rig;
pub use walking::{Walk, WalkResult, duration, walk};

use crate::{frame::CoordinateFrame, mapping::JointMap, math::Transform, motion::Clip, skeleton::Skeleton};

/// Why a clip or a character cannot walk.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LocomotionError {
    /// The character lacks a bone the walker needs.
    #[error("the character has no mapped {0}")]
    Missing(&'static str),
    /// The character cannot be retargeted onto itself (required bones missing).
    #[error("{0}")]
    Rig(String),
    /// A clip without two touch-downs of the left foot.
    #[error("{0}: no full step cycle (two touch-downs of the left foot)")]
    NoCycle(String),
    /// A clip whose cycle does not travel where the character faces.
    #[error("{0}: does not walk forward")]
    NotForward(String),
    /// A clip whose cycle does not repeat.
    #[error("{0}: its step cycle does not repeat (a start or a stop?)")]
    NotPeriodic(String),
    /// No walking clip at all.
    #[error("no walking clip to blend (forward, repeating step cycles)")]
    NoGaits,
}

/// A turn about +Y by `theta` radians.
fn yaw(theta: f32) -> Quat {
    Quat::from_rotation_y(theta)
}

/// The heading of a direction (yaw, radians from +Z toward +X).
fn heading_of(v: Vec3) -> f32 {
    v.x.atan2(v.z)
}

/// An angle wrapped into -π..π.
fn wrap(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(t) - std::f32::consts::PI
}

/// A character ready to walk: its rig, map and step cycles.
#[derive(Clone, Debug)]
pub struct Walker {
    /// The rig.
    pub rig: Rig,
    /// Its joint map.
    pub map: JointMap,
    /// Its walking clips, cut to step cycles.
    pub gaits: Vec<Gait>,
}

impl Walker {
    /// A walker from clips already on the character's skeleton: those that make a forward,
    /// repeating step cycle become its gaits, the others are left out. `None` when the
    /// character cannot walk (legs or feet unmapped) or no clip makes a cycle.
    #[must_use]
    pub fn from_clips<'c>(
        skeleton: &Skeleton,
        frame: &CoordinateFrame,
        map: &JointMap,
        clips: impl IntoIterator<Item = (&'c str, &'c Clip)>,
    ) -> Option<Self> {
        let rig = Rig::new(skeleton, frame, map).ok()?;
        let gaits: Vec<Gait> =
            clips.into_iter().filter_map(|(name, clip)| Gait::new(&rig, skeleton, map, name, clip).ok()).collect();
        (!gaits.is_empty()).then(|| Self { rig, map: map.clone(), gaits })
    }

    /// Walks from `standing` to `target` at up to `speed` m/s, `fps` frames per second.
    ///
    /// # Errors
    /// No gaits.
    pub fn walk_to(
        &self,
        skeleton: &Skeleton,
        standing: &[Transform],
        target: Vec3,
        speed: f32,
        fps: f32,
    ) -> Result<WalkResult, LocomotionError> {
        walk(&self.rig, skeleton, &self.map, &self.gaits, standing, &Walk { waypoints: vec![target], speed, fps })
    }
}
