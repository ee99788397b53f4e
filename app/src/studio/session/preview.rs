//! The retarget preview: the source clip baked onto the target (with and without foot plants),
//! its metrics and the foot paths and contacts the views draw.

use glam::Vec3;
use retarget_core::{
    Clip, Transform,
    mapping::{self, HUMANOID, JointMap},
    metrics::{self, Metrics},
    retarget::{self, RetargetOptions, Retargeter},
};

use super::{Session, Status};
use crate::render::world_positions;

/// The baked retarget of the source's first clip onto the target.
pub struct Preview {
    /// One target pose per source frame.
    pub poses: Vec<Vec<Transform>>,
    /// Seconds per frame.
    pub period: f32,
    /// Quality metrics (with foot-plant enforcement).
    pub metrics: Metrics,
    /// World paths of the target's feet (final).
    pub foot_paths: Vec<Vec<Vec3>>,
    /// The same paths without foot-plant enforcement (empty when enforcement is off).
    pub raw_foot_paths: Vec<Vec<Vec3>>,
    /// Metrics without foot-plant enforcement (when it is on).
    pub raw_metrics: Option<Metrics>,
    /// World paths of the source's feet (left, right where mapped).
    pub source_paths: Vec<Vec<Vec3>>,
    /// The source's foot paths as the target should follow them: scaled by the root scale
    /// about the world origin and set on the target's floor.
    pub scaled_source_paths: Vec<Vec<Vec3>>,
    /// Per source foot and frame: the foot is planted (as the foot-plant pass detects it).
    pub contacts: Vec<Vec<bool>>,
    /// Only the first [`PREVIEW_FRAMES`] of a longer take were baked (export moves all of it).
    pub truncated: bool,
}

/// Most frames the studio bakes for the preview (a minute at 120 Hz): a longer take
/// previews its start, baked in windows so memory stays bounded, and exports whole.
pub const PREVIEW_FRAMES: usize = 7_200;

impl Session {
    /// Bakes the preview again (and drops behavior results made for the old target or map).
    pub(super) fn rebuild_preview(&mut self) {
        self.preview = None;
        // Tests and performances were made for the old target or map.
        self.behavior_tests = None;
        self.shown_trial = None;
        self.performance = None;
        self.objects.clear();
        let (Some(src), Some(tgt)) = (&self.source, &self.target) else { return };
        let Some(clip) = src.imported.clips.get(self.clip) else { return };
        if !(src.is_humanoid() && tgt.is_humanoid()) {
            return;
        }
        let missing = missing_required(&src.map, &tgt.map);
        if !missing.is_empty() {
            self.status = Some(Status {
                text: format!("Cannot retarget until these bones are mapped: {}", missing.join(", ")),
                is_error: true,
            });
            return;
        }
        let build = |options: RetargetOptions| {
            Retargeter::new(
                (&src.imported.skeleton, &src.imported.frame, &src.map),
                (&tgt.imported.skeleton, &tgt.imported.frame, &tgt.map),
                options,
            )
        };
        let rt = match build(self.options) {
            Ok(r) => r,
            Err(e) => {
                self.status = Some(Status { text: format!("Cannot retarget: {e}"), is_error: true });
                return;
            }
        };
        let (s, t) = (&src.imported.skeleton, &tgt.imported.skeleton);
        let frames = clip.frame_count().min(PREVIEW_FRAMES);
        let truncated = clip.frame_count() > frames;
        let bake = |rt: &Retargeter| -> Vec<Vec<Transform>> {
            if !truncated {
                return retarget::bake_poses(rt, s, clip, t, &src.map, &tgt.map);
            }
            let per_second = (1.0 / clip.frame_period()).round().max(1.0) as usize;
            let mut poses = Vec::with_capacity(frames);
            retarget::bake_windowed(rt, s, clip, t, &src.map, &tgt.map, frames, 2 * per_second, &mut |_, p| {
                poses.push(p.to_vec());
                poses.len() < frames
            });
            poses
        };
        let poses = bake(&rt);
        let m = metrics::evaluate(&rt, s, clip, &src.map, t, &poses, &tgt.map);
        let feet: Vec<usize> =
            ["leftFoot", "rightFoot"].iter().filter_map(|b| mapping::bone(b).and_then(|b| tgt.map.get(b))).collect();
        let paths = |poses: &[Vec<Transform>]| -> Vec<Vec<Vec3>> {
            let world: Vec<Vec<Vec3>> = poses.iter().map(|p| world_positions(&tgt.imported, p)).collect();
            feet.iter().map(|&f| world.iter().map(|p| p[f]).collect()).collect()
        };
        let foot_paths = paths(&poses);
        // The same transfer without foot plants, for the overlay and the plot.
        let (raw_foot_paths, raw_metrics) = match self.options.foot_plant {
            true => match build(RetargetOptions { foot_plant: false, ..self.options }) {
                Ok(rt0) => {
                    let raw = bake(&rt0);
                    let m0 = metrics::evaluate(&rt0, s, clip, &src.map, t, &raw, &tgt.map);
                    (paths(&raw), Some(m0))
                }
                Err(_) => (Vec::new(), None),
            },
            false => (Vec::new(), None),
        };
        // The source's feet, as drawn in its view and as the target should follow them.
        let grounded = rt.with_source_floor_from(s, clip, &src.map);
        let (src_floor, ..) = grounded.source_world();
        let (tgt_floor, ..) = grounded.target_world();

        let src_feet: Vec<usize> =
            ["leftFoot", "rightFoot"].iter().filter_map(|b| mapping::bone(b).and_then(|b| src.map.get(b))).collect();
        let mut local = s.rest_local().to_vec();
        let src_world: Vec<Vec<Vec3>> = (0..frames)
            .map(|f| {
                clip.sample(s, clip.frame_time(f), &mut local);
                world_positions(&src.imported, &local)
            })
            .collect();
        let source_paths: Vec<Vec<Vec3>> = src_feet.iter().map(|&f| src_world.iter().map(|p| p[f]).collect()).collect();
        let scaled_source_paths = source_paths
            .iter()
            .map(|path| {
                path.iter()
                    .map(|q| grounded.scale_travel(Vec3::new(q.x, q.y - src_floor, q.z)) + Vec3::Y * tgt_floor)
                    .collect()
            })
            .collect();
        let (src_leg, _) = grounded.leg_lengths();
        let contacts = source_paths
            .iter()
            .map(|path| retarget::footplant::detect_contacts(path, src_leg, clip.frame_period()))
            .collect();
        self.preview = Some(Preview {
            poses,
            period: clip.frame_period(),
            metrics: m,
            foot_paths,
            raw_foot_paths,
            raw_metrics,
            source_paths,
            scaled_source_paths,
            contacts,
            truncated,
        });
        if truncated {
            self.status = Some(long_take_note(clip, frames));
        }
    }
}

/// The bones a transfer needs ([`retarget::needs`]) that either map lacks, named with their
/// side (`source hips`, `target leftFoot`). A hand is not among them: without one the arm
/// follows to its forearm, as the CLI's transfer does.
fn missing_required(src: &JointMap, tgt: &JointMap) -> Vec<String> {
    [(src, "source"), (tgt, "target")]
        .iter()
        .flat_map(|(m, which)| {
            HUMANOID
                .iter()
                .enumerate()
                .filter(|(b, d)| retarget::needs(d.name) && m.get(*b).is_none())
                .map(move |(_, d)| format!("{which} {}", d.name))
        })
        .collect()
}

/// The status line for a take longer than the preview: how long it is and how much is shown.
fn long_take_note(clip: &Clip, frames: usize) -> Status {
    let minutes = |f: usize| {
        let s = (f as f32 * clip.frame_period()).round() as usize;
        format!("{}:{:02}", s / 60, s % 60)
    };
    Status {
        text: format!(
            "{} is {} long: the preview shows its first {}; export transfers the whole take",
            clip.name(),
            minutes(clip.frame_count()),
            minutes(frames)
        ),
        is_error: false,
    }
}
