//! Procedural motion synthesiser for the built-in behavior set, on the canonical skeleton.
//!
//! Nothing here replays keys: locomotion is planned from footsteps (see [`locomotion`]), standing
//! behaviors are shaped rotations and IK goals inside smooth envelopes (see [`gesture`]). Every
//! clip states which feet are planted on which frame, so tests can check that planted feet do
//! not move.

pub mod gesture;
pub mod locomotion;
pub mod long;
pub mod rig;

use serde::{Deserialize, Serialize};

pub use gesture::Gesture;
pub use locomotion::{Direction, Locomotion};
use rig::Rig;

use crate::{
    math::Transform,
    motion::{Clip, ClipError},
    retarget::poses_to_clip,
};

/// What to synthesise: the `synth` block of a behavior-set manifest entry.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "camelCase", deny_unknown_fields)]
pub enum Spec {
    /// Walk, jog or run.
    #[serde(rename_all = "camelCase")]
    Locomotion {
        /// Metres per second.
        speed: f32,
        /// Degrees per second, positive turns left.
        #[serde(default)]
        turn_rate: f32,
        /// Direction of travel.
        #[serde(default = "forward")]
        direction: Direction,
        /// Gait cycles at full speed.
        #[serde(default = "two")]
        cycles: u32,
        /// Starts from standing.
        #[serde(default)]
        start: bool,
        /// Stops to standing.
        #[serde(default)]
        stop: bool,
    },
    /// Standing idle with breathing.
    Idle {
        /// Seconds.
        duration: f32,
    },
    /// Waving the right hand.
    Wave {
        /// Seconds.
        duration: f32,
    },
    /// Pointing forward-right.
    Point {
        /// Seconds.
        duration: f32,
    },
    /// Beat gestures.
    Beat {
        /// Seconds.
        duration: f32,
    },
    /// Head nods.
    Nod {
        /// Seconds.
        duration: f32,
    },
    /// Head shakes.
    Shake {
        /// Seconds.
        duration: f32,
    },
    /// Reaching with the right hand to a point in front.
    Reach {
        /// Height of the point above the floor, metres.
        height: f32,
        /// Seconds.
        duration: f32,
    },
}

fn forward() -> Direction {
    Direction::Forward
}

fn two() -> u32 {
    2
}

/// Why a spec cannot be synthesised.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// A parameter is outside what the synthesiser supports.
    #[error("{field} = {value} is outside {range}")]
    OutOfRange {
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: f32,
        /// What is allowed.
        range: &'static str,
    },
}

impl Spec {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), SpecError> {
        let check = |field: &'static str, value: f32, lo: f32, hi: f32, range: &'static str| {
            if value.is_finite() && (lo..=hi).contains(&value) {
                Ok(())
            } else {
                Err(SpecError::OutOfRange { field, value, range })
            }
        };
        match *self {
            Self::Locomotion { speed, turn_rate, cycles, .. } => {
                check("speed", speed, 0.2, 4.5, "0.2..=4.5 m/s")?;
                check("turnRate", turn_rate, -120.0, 120.0, "-120..=120 degrees per second")?;
                check("cycles", cycles as f32, 1.0, 20.0, "1..=20")
            }
            Self::Reach { height, duration } => {
                check("height", height, 0.3, 1.95, "0.3..=1.95 m")?;
                check("duration", duration, 2.5, 30.0, "2.5..=30 s")
            }
            Self::Idle { duration }
            | Self::Wave { duration }
            | Self::Point { duration }
            | Self::Beat { duration }
            | Self::Nod { duration }
            | Self::Shake { duration } => check("duration", duration, 2.0, 120.0, "2..=120 s"),
        }
    }

    /// Travel speed (m/s) and turn rate (degrees/s) the clip is made for (0 for standing ones).
    #[must_use]
    pub fn speed_and_turn(&self) -> (f32, f32) {
        match *self {
            Self::Locomotion { speed, turn_rate, .. } => (speed, turn_rate),
            _ => (0.0, 0.0),
        }
    }
}

/// A synthesised clip: local poses per frame and the planted flags per foot.
#[derive(Clone, Debug)]
pub struct Synthesized {
    /// Local transforms of every canonical joint, per frame.
    pub poses: Vec<Vec<Transform>>,
    /// Whether the left (0) and right (1) foot is planted, per frame.
    pub contacts: [Vec<bool>; 2],
    /// Frames per second.
    pub rate: f32,
    /// Frames on which a planted foot was out of reach of its leg, or a held hand goal out of
    /// reach of the arm (0 for a valid clip).
    pub unreachable: usize,
}

impl Synthesized {
    /// The poses as a clip on the canonical skeleton.
    pub fn to_clip(&self, name: &str) -> Result<Clip, ClipError> {
        poses_to_clip(name, 1.0 / self.rate, &crate::canonical::skeleton(), &self.poses)
    }
}

/// Synthesises a clip on the canonical skeleton at `rate` frames per second.
pub fn synthesize(spec: &Spec, rate: f32) -> Result<Synthesized, SpecError> {
    spec.validate()?;
    let rig = Rig::canonical();
    Ok(match *spec {
        Spec::Locomotion { speed, turn_rate, direction, cycles, start, stop } => locomotion::synthesize(
            &rig,
            &Locomotion { speed, turn_rate: turn_rate.to_radians(), direction, cycles, start, stop },
            rate,
        ),
        Spec::Idle { duration } => gesture::synthesize(&rig, Gesture::Idle, duration, rate),
        Spec::Wave { duration } => gesture::synthesize(&rig, Gesture::Wave, duration, rate),
        Spec::Point { duration } => gesture::synthesize(&rig, Gesture::Point, duration, rate),
        Spec::Beat { duration } => gesture::synthesize(&rig, Gesture::Beat, duration, rate),
        Spec::Nod { duration } => gesture::synthesize(&rig, Gesture::Nod, duration, rate),
        Spec::Shake { duration } => gesture::synthesize(&rig, Gesture::Shake, duration, rate),
        Spec::Reach { height, duration } => gesture::synthesize(&rig, Gesture::Reach(height), duration, rate),
    })
}
