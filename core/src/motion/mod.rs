//! Animation clips: keyframed per-joint tracks and sampling.

mod clip;
mod track;

pub use clip::{Clip, ClipError, JointTrack};
pub use track::{Interpolation, Timeline, Track, TrackError, shared_tracks};
