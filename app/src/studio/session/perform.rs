//! Behaviors on the target: the behavior battery, and BML scripts performed with the source's
//! clips (retargeted) and the scene objects a script may name.

use glam::Vec3;
use retarget_core::{
    Clip, Transform,
    io::gltf::MorphWeights,
    retarget::{self, Retargeter},
};

use super::{Document, Session, Status};

/// A BML script performed on the target.
pub struct Performance {
    /// One target pose per frame.
    pub poses: Vec<Vec<Transform>>,
    /// Seconds per frame.
    pub period: f32,
    /// The behaviors with their sync points.
    pub schedule: Vec<retarget_core::behavior::bml::Timed>,
    /// The scene objects it may look at or reach for (name, world point).
    pub objects: Vec<(String, Vec3)>,
    /// The face's morph-target weights, one set per frame (empty where the script neither
    /// speaks nor makes a face).
    pub morphs: MorphWeights,
    /// The voice, where the script speaks.
    pub voice: Option<Voice>,
}

/// A performance's voice: mono 16-bit samples from its start.
#[derive(Clone, Debug)]
pub struct Voice {
    /// Samples per second.
    pub rate: u32,
    /// The samples (shared with the player that plays them).
    pub samples: std::sync::Arc<[i16]>,
}

/// The script the BML box starts with.
pub const DEFAULT_BML: &str = r#"<bml id="hello">
  <gaze id="look" target="visitor" start="0" end="5"/>
  <head id="yes" lexeme="NOD" repeats="2" start="look:ready+0.3"/>
  <animation id="hi" name="wave" start="yes:end"/>
  <reach id="take" target="cup" start="hi:end"/>
</bml>"#;

impl Session {
    /// The target's body for the controllers, or why there is none.
    fn target_body(&self) -> Result<(&Document, retarget_core::behavior::controllers::Body), String> {
        let tgt = self.target.as_ref().ok_or("Open a target character first")?;
        if !tgt.is_humanoid() {
            return Err(format!("{} is not a humanoid", tgt.path.display()));
        }
        let body =
            retarget_core::behavior::controllers::Body::new(&tgt.imported.skeleton, &tgt.imported.frame, &tgt.map)
                .map_err(|e| format!("Cannot run behaviors on the target: {e}"))?;
        Ok((tgt, body))
    }

    /// The target's walker: the source's walking clips moved onto it and cut to step cycles.
    fn walker(&self, tgt: &Document) -> Option<retarget_core::behavior::locomotion::Walker> {
        let t = &tgt.imported.skeleton;
        let src = self.source.as_ref().filter(|src| src.is_humanoid())?;
        let rt = Retargeter::new(
            (&src.imported.skeleton, &src.imported.frame, &src.map),
            (t, &tgt.imported.frame, &tgt.map),
            self.options,
        )
        .ok()?;
        let moved: Vec<(String, Clip)> = src
            .imported
            .clips
            .iter()
            .filter_map(|c| {
                Some((
                    c.name().to_string(),
                    retarget::bake(&rt, &src.imported.skeleton, c, t, &src.map, &tgt.map).ok()?,
                ))
            })
            .collect();
        retarget_core::behavior::locomotion::Walker::from_clips(
            t,
            &tgt.imported.frame,
            &tgt.map,
            moved.iter().map(|(n, c)| (n.as_str(), c)),
        )
    }

    /// Runs the behavior battery on the target (and walks, with the source's walking clips).
    pub(super) fn run_behavior_tests(&mut self) {
        match self.target_body() {
            Ok((tgt, body)) => {
                let s = &tgt.imported.skeleton;
                let mut trials = retarget_core::behavior::controllers::battery_trials(&body, s, s.rest_local());
                // Walking to a point and back, with the source's walking clips, if it has any.
                if let Some(w) = self.walker(tgt) {
                    let (home, _) = w.rig.placement(s, s.rest_local());
                    for result in crate::behaviors::walk_tests(&w, s, s.rest_local()) {
                        trials.push(retarget_core::behavior::controllers::Trial {
                            result,
                            pose: s.rest_local().to_vec(),
                            target: Some(home),
                            gaze_origin: None,
                        });
                    }
                }
                let passed = trials.iter().filter(|t| t.result.pass).count();
                self.status = Some(Status {
                    text: format!("Behavior tests: {passed} of {} pass on the target", trials.len()),
                    is_error: passed < trials.len(),
                });
                self.behavior_tests = Some(trials);
                self.shown_trial = None;
            }
            Err(e) => self.status = Some(Status { text: e, is_error: true }),
        }
    }

    /// Parses, schedules and performs a BML script on the target, with the source's clips
    /// (retargeted) for `animation` and its `idle` clip, if any, as the base.
    pub(super) fn perform(&mut self, text: &str) {
        use retarget_core::behavior::bml;
        let result = (|| -> Result<Performance, String> {
            let script = bml::parse(text).map_err(|e| format!("BML: {e}"))?;
            let (tgt, body) = self.target_body()?;
            let t = &tgt.imported.skeleton;
            // The source clips the script names, and its idle, moved onto the target.
            let mut names: Vec<String> = script
                .behaviors
                .iter()
                .filter_map(|b| match &b.kind {
                    bml::Kind::Animation { name } => Some(name.clone()),
                    _ => None,
                })
                .collect();
            names.push("idle".into());
            let mut clips: Vec<(String, Vec<Vec<Transform>>, f32)> = Vec::new();
            if let Some(src) = &self.source
                && src.is_humanoid()
            {
                for c in src.imported.clips.iter().filter(|c| names.iter().any(|n| n == c.name())) {
                    let rt = Retargeter::new(
                        (&src.imported.skeleton, &src.imported.frame, &src.map),
                        (t, &tgt.imported.frame, &tgt.map),
                        self.options,
                    )
                    .map_err(|e| format!("Cannot retarget {}: {e}", c.name()))?;
                    let poses = retarget::bake_poses(&rt, &src.imported.skeleton, c, t, &src.map, &tgt.map);
                    clips.push((c.name().to_string(), poses, c.frame_period()));
                }
            }
            // A script that walks: the source's walking clips, moved onto the target, cut to
            // step cycles.
            let walker = if script.behaviors.iter().any(|b| matches!(b.kind, bml::Kind::Locomotion { .. })) {
                self.walker(tgt)
            } else {
                None
            };
            let clip = |name: &str| clips.iter().find(|c| c.0 == name);
            // Speech is said (espeak-ng) so its length and its marks' times are known.
            let spoken = crate::bml::speak(&script).map_err(|e| format!("BML: {e}"))?;
            let said = |k: &bml::Kind| crate::bml::said(&script, &spoken, k).map(|s| &s.utterance);
            let word_start = |k: &bml::Kind, at: usize| said(k).and_then(|u| u.time_at_char(at));
            let timed = bml::schedule_with(
                &script,
                &|k| match k {
                    bml::Kind::Speech { .. } => said(k).map(|u| u.duration),
                    bml::Kind::Animation { name } => clip(name).map(|c| c.1.len().saturating_sub(1) as f32 * c.2),
                    bml::Kind::Locomotion { target: bml::Target::Point(p), speed } => Some(match &walker {
                        Some(w) => {
                            let (at, heading) = w.rig.placement(t, t.rest_local());
                            let walk = retarget_core::behavior::locomotion::Walk {
                                waypoints: vec![*p],
                                speed: *speed,
                                fps: 30.0,
                            };
                            retarget_core::behavior::locomotion::duration(&w.gaits, at, heading, &walk)
                        }
                        None => 4.0,
                    }),
                    bml::Kind::Locomotion { .. } => Some(4.0),
                    _ => None,
                },
                &word_start,
            )
            .map_err(|e| format!("BML: {e}"))?;
            let sample = |c: &(String, Vec<Vec<Transform>>, f32), t: f32, looped: bool, out: &mut [Transform]| {
                let n = c.1.len().max(1);
                let f = (t / c.2.max(1e-6)).round() as usize;
                let f = if looped { f % n } else { f.min(n - 1) };
                if let Some(p) = c.1.get(f) {
                    out.copy_from_slice(p);
                }
            };
            let base = |time: f32, out: &mut [Transform]| match clip("idle") {
                Some(c) => sample(c, time, true, out),
                None => out.copy_from_slice(t.rest_local()),
            };
            let animation = |name: &str, time: f32, out: &mut [Transform]| match clip(name) {
                Some(c) => {
                    sample(c, time, false, out);
                    true
                }
                None => false,
            };
            let objects = if self.objects.is_empty() { scene_objects(&body) } else { self.objects.clone() };
            let find = |name: &str| objects.iter().find(|(n, _)| n == name).map(|(_, p)| *p);
            let stage = bml::Stage {
                body: &body,
                skeleton: t,
                base: &base,
                animation: &animation,
                objects: &find,
                walker: walker.as_ref(),
            };
            let mut poses = bml::perform(&stage, &timed, 30.0).map_err(|e| format!("BML: {e}"))?;
            // The face (speech, expressions, blinks) and the voice, as `retarget bml` makes them.
            let faces = timed.iter().any(|b| matches!(b.kind, bml::Kind::Face { .. }));
            let (morphs, voice) = if spoken.is_empty() && !faces {
                (MorphWeights::default(), None)
            } else {
                let (morphs, _) =
                    crate::bml::face_track((&tgt.imported, &tgt.map, &body), &timed, &spoken, 30.0, &mut poses);
                let voice = (!spoken.is_empty()).then(|| {
                    let (rate, samples) = crate::bml::mix(&timed, &spoken, poses.len() as f32 / 30.0);
                    Voice { rate, samples: samples.into() }
                });
                (morphs, voice)
            };
            Ok(Performance { poses, period: 1.0 / 30.0, schedule: timed, objects, morphs, voice })
        })();
        match result {
            Ok(p) => {
                self.objects.clone_from(&p.objects);
                self.last_script = Some(text.to_string());
                self.status = Some(Status {
                    text: format!(
                        "Performing {} behaviors over {:.1} s on the target",
                        p.schedule.len(),
                        p.poses.len() as f32 * p.period
                    ),
                    is_error: false,
                });
                self.performance = Some(p);
                self.shown_trial = None;
                self.time = 0.0;
                self.playing = true;
            }
            Err(e) => self.status = Some(Status { text: e, is_error: true }),
        }
    }
}

/// The scene objects a BML script in the studio may name: `visitor` (a face 2 m in front, a
/// little to the target's left), `cup` (within reach of the right hand), `ball` (up to the
/// right), `door` (far to the left).
#[must_use]
pub fn scene_objects(body: &retarget_core::behavior::controllers::Body) -> Vec<(String, Vec3)> {
    let (right_shoulder, len) = retarget_core::behavior::controllers::arm_reach(body, 1);
    let eye = body.rest_world.iter().map(|p| p.y).fold(0.0f32, f32::max) * 0.93;
    let at = |fwd: f32, left: f32, up: f32| body.forward * fwd + body.left * left + Vec3::Y * up;
    vec![
        ("visitor".into(), at(2.0, 0.4, eye)),
        ("cup".into(), right_shoulder + (body.forward - body.left * 0.2 - Vec3::Y * 0.5).normalize() * 0.8 * len),
        ("ball".into(), at(1.5, -1.0, eye + 0.6)),
        ("door".into(), at(1.0, 3.0, eye)),
    ]
}
