//! A clip: a set of joint tracks with a nominal frame rate.

use glam::{Quat, Vec3};

use super::track::{self, Track};
use crate::{
    math::Transform,
    skeleton::{JointIndex, Skeleton},
};

/// The animated channels of one joint. A missing channel keeps the joint's rest value.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTrack {
    /// Joint in the clip's skeleton.
    pub joint: JointIndex,
    /// Local translation, where the file animates it (BVH position channels, glTF translation).
    pub translation: Option<Track<Vec3>>,
    /// Local rotation.
    pub rotation: Option<Track<Quat>>,
    /// Local scale (glTF only).
    pub scale: Option<Track<Vec3>>,
}

/// Why a clip was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClipError {
    /// Frame rate not finite and positive.
    #[error("frame rate {0} is not a positive number")]
    BadFrameRate(f32),
    /// A track names a joint the skeleton does not have.
    #[error("a track animates joint #{joint}, but the skeleton has {count} joints")]
    JointOutOfRange {
        /// Joint index in the track.
        joint: usize,
        /// Joints in the skeleton.
        count: usize,
    },
    /// Two tracks animate the same joint.
    #[error("two tracks animate joint #{0}")]
    DuplicateJoint(usize),
}

/// Largest channel group (bytes) whose keys [`Clip::new`] re-stores frame by frame; longer takes
/// (an hour of mocap) keep one array per track rather than briefly holding both layouts.
const INTERLEAVE_MAX_BYTES: usize = 128 << 20;

/// Motion for one skeleton.
///
/// Invariants: `frame_period > 0`, `duration >= 0`, tracks sorted by joint and unique per joint,
/// every joint index `< skeleton.len()` of the skeleton it was built for.
///
/// The nominal frame timing is kept as a period (seconds per frame), as BVH stores it, so frame
/// `f` is at exactly `f * period` and BVH keys are hit exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    name: String,
    frame_period: f32,
    duration: f32,
    tracks: Vec<JointTrack>,
}

impl Clip {
    /// Builds a clip for a skeleton with `joint_count` joints. The duration is the last key time.
    pub fn new(
        name: impl Into<String>,
        frame_rate: f32,
        mut tracks: Vec<JointTrack>,
        joint_count: usize,
    ) -> Result<Self, ClipError> {
        if !(frame_rate.is_finite() && frame_rate > 0.0) {
            return Err(ClipError::BadFrameRate(frame_rate));
        }
        tracks.sort_by_key(|t| t.joint);
        for (i, t) in tracks.iter().enumerate() {
            if t.joint >= joint_count {
                return Err(ClipError::JointOutOfRange { joint: t.joint, count: joint_count });
            }
            if i > 0 && tracks[i - 1].joint == t.joint {
                return Err(ClipError::DuplicateJoint(t.joint));
            }
        }
        let mut duration: f32 = 0.0;
        for t in &tracks {
            for times in [
                t.translation.as_ref().map(Track::times),
                t.rotation.as_ref().map(Track::times),
                t.scale.as_ref().map(Track::times),
            ]
            .into_iter()
            .flatten()
            {
                duration = duration.max(times[times.len() - 1]);
            }
        }
        // Keys of tracks on one grid stored frame by frame: playback reads memory in order.
        let budget = INTERLEAVE_MAX_BYTES / std::mem::size_of::<Quat>();
        track::interleave(&mut tracks.iter_mut().filter_map(|t| t.rotation.as_mut()).collect::<Vec<_>>(), budget);
        let budget = INTERLEAVE_MAX_BYTES / std::mem::size_of::<Vec3>();
        track::interleave(&mut tracks.iter_mut().filter_map(|t| t.translation.as_mut()).collect::<Vec<_>>(), budget);
        Ok(Self { name: name.into(), frame_period: 1.0 / frame_rate, duration, tracks })
    }

    /// Builds a clip whose frames are `frame_period` seconds apart (BVH `Frame Time`).
    pub fn with_frame_period(
        name: impl Into<String>,
        frame_period: f32,
        tracks: Vec<JointTrack>,
        joint_count: usize,
    ) -> Result<Self, ClipError> {
        let mut c = Self::new(name, 1.0 / frame_period, tracks, joint_count)?;
        c.frame_period = frame_period;
        Ok(c)
    }

    /// Clip name (BVH: the file stem the caller gives; glTF: the animation name).
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Nominal frames per second (BVH: 1 / Frame Time; glTF: estimated from key spacing).
    #[must_use]
    pub fn frame_rate(&self) -> f32 {
        1.0 / self.frame_period
    }

    /// Seconds per frame.
    #[must_use]
    pub fn frame_period(&self) -> f32 {
        self.frame_period
    }

    /// Seconds from time 0 to the last key.
    #[must_use]
    pub fn duration(&self) -> f32 {
        self.duration
    }

    /// Number of frames at the nominal rate, counting both ends.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        (self.duration / self.frame_period).round() as usize + 1
    }

    /// The tracks, sorted by joint.
    #[must_use]
    pub fn tracks(&self) -> &[JointTrack] {
        &self.tracks
    }

    /// True when no track changes its value: a take that holds one pose (Mixamo's empty
    /// "Take 001", a bind-pose export), however long.
    #[must_use]
    pub fn is_still(&self) -> bool {
        fn still_vec(t: Option<&Track<Vec3>>) -> bool {
            t.is_none_or(|t| {
                let (a, n) = (t.key_value(0), t.times().len());
                let tol = 1e-5 * a.length().max(1.0);
                (1..n).all(|k| (t.key_value(k) - a).abs().max_element() <= tol)
            })
        }
        fn still_quat(t: Option<&Track<Quat>>) -> bool {
            t.is_none_or(|t| {
                let a = t.key_value(0);
                (1..t.times().len()).all(|k| t.key_value(k).dot(a).abs() >= 1.0 - 1e-9)
            })
        }
        self.tracks.iter().all(|t| {
            still_vec(t.translation.as_ref()) && still_quat(t.rotation.as_ref()) && still_vec(t.scale.as_ref())
        })
    }

    /// Time of frame `f` at the nominal rate.
    #[must_use]
    pub fn frame_time(&self, f: usize) -> f32 {
        (f as f32 * self.frame_period).min(self.duration)
    }

    /// Samples the pose at `t` seconds (clamped) into `out`, which must hold one transform per
    /// joint of `skeleton`. Joints and channels without a track take the rest pose. No allocation.
    pub fn sample(&self, skeleton: &Skeleton, t: f32, out: &mut [Transform]) {
        let n = out.len().min(skeleton.len());
        out[..n].copy_from_slice(&skeleton.rest_local()[..n]);
        self.sample_tracks(t, out, |_| true);
    }

    /// [`Self::sample`] of the joints marked in `wanted` alone: the others' entries in `out`
    /// are left as they were (the caller fills them once, with the rest pose).
    pub(crate) fn sample_only(&self, t: f32, wanted: &[bool], out: &mut [Transform]) {
        self.sample_tracks(t, out, |j| wanted.get(j).copied().unwrap_or(false));
    }

    fn sample_tracks(&self, t: f32, out: &mut [Transform], wanted: impl Fn(usize) -> bool) {
        for track in self.tracks.iter().filter(|t| wanted(t.joint)) {
            let Some(o) = out.get_mut(track.joint) else { continue };
            if let Some(tr) = &track.translation {
                o.translation = tr.sample(t);
            }
            if let Some(r) = &track.rotation {
                o.rotation = r.sample(t);
            }
            if let Some(s) = &track.scale {
                o.scale = s.sample(t);
            }
        }
    }
}
