//! Standing behaviors: idle with breathing, wave, point, beat gestures, head nod and shake, and
//! reaches at a height. Feet stay planted (leg IK every frame); the pelvis shifts and lowers as
//! the behavior needs; arms move by shaped rotations or by two-bone IK to a hand goal, always
//! inside smooth envelopes so clips start and end in the same relaxed stance.

use std::f32::consts::TAU;

use glam::{Quat, Vec3};

use super::{
    Synthesized,
    locomotion::relax_fingers,
    rig::{Rig, SIDES, ease, envelope, yaw},
};
use crate::math::Transform;

/// A standing behavior.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gesture {
    /// Breathing, weight shifts and small looks around.
    Idle,
    /// Waving with the right hand.
    Wave,
    /// Pointing forward-right with the right index finger.
    Point,
    /// Rhythmic beats of both forearms, as when speaking.
    Beat,
    /// Head nods.
    Nod,
    /// Head shakes.
    Shake,
    /// The right hand reaching to a point in front at this height (metres).
    Reach(f32),
}

/// Arms hanging relaxed at the sides.
fn relaxed_arm(rig: &Rig, pose: &mut [Transform], s: usize, t: f32, hz: f32) {
    let sg = SIDES[s];
    let l = &rig.side[s];
    let drift = 0.02 * (TAU * hz * t + s as f32).sin();
    pose[l.shoulder].rotation = Quat::from_rotation_z(-sg * 0.04);
    pose[l.upper_arm].rotation =
        Quat::from_rotation_z(sg * 0.04) * Quat::from_rotation_x(-0.05 - drift) * Quat::from_rotation_z(-sg * 1.28);
    pose[l.lower_arm].rotation = Quat::from_rotation_y(-sg * 0.25);
    pose[l.twist].rotation = Quat::IDENTITY;
    pose[l.hand].rotation = Quat::from_rotation_z(-sg * 0.1);
    relax_fingers(rig, pose, s, 0.3);
}

/// What a standing clip keeps from frame to frame: where the feet stand, the pelvis at rest,
/// and the slow idle rhythms (whole cycles over the clip, so it loops).
struct Standing {
    gesture: Gesture,
    duration: f32,
    /// Ankle positions and toe-out yaw of the planted feet.
    feet: [Vec3; 2],
    toe_out: [f32; 2],
    /// Hips height at rest.
    rest_hips: f32,
    /// Breathing, weight shift, looking around and arm drift, Hz.
    breath_hz: f32,
    shift_hz: f32,
    look_hz: f32,
    drift_hz: f32,
}

impl Standing {
    /// The stance of `gesture` over `duration` seconds.
    fn new(rig: &Rig, gesture: Gesture, duration: f32) -> Self {
        let skeleton = &rig.skeleton;
        let rest_pos = skeleton.rest_positions();
        let ankle_h = rig.ankle_height();
        let feet: [Vec3; 2] = [0, 1].map(|s| {
            let p = rest_pos[rig.side[s].foot];
            Vec3::new(p.x * 1.1, ankle_h, p.z)
        });
        let toe_out = [0.12f32, -0.12];
        let rest_hips = rig.offset[rig.hips].y;
        // Whole cycles of the slow idle rhythms over the clip, so it loops.
        let cycles = |hz: f32| (hz * duration).round().max(1.0) / duration;
        let (breath_hz, shift_hz, look_hz, drift_hz) = (cycles(0.25), cycles(0.1), cycles(0.07), cycles(0.23));
        Self { gesture, duration, feet, toe_out, rest_hips, breath_hz, shift_hz, look_hz, drift_hz }
    }

    /// The pose at `t` seconds, and how many of its IK goals were out of reach.
    fn pose(&self, rig: &Rig, t: f32) -> (Vec<Transform>, usize) {
        let mut pose: Vec<Transform> = rig.skeleton.rest_local().to_vec();
        let mut unreachable = 0;
        self.set_body(rig, &mut pose, t);
        let mut look = self.head_look(t);
        // Legs: feet planted.
        for s in 0..2 {
            let r = yaw(self.toe_out[s]);
            if !rig.set_leg(&mut pose, s, self.feet[s], r * Vec3::Z, r, r) {
                unreachable += 1;
            }
        }
        for s in 0..2 {
            relaxed_arm(rig, &mut pose, s, t, self.drift_hz);
        }
        let duration = self.duration;
        match self.gesture {
            Gesture::Wave => wave(rig, &mut pose, t, duration, &mut look),
            Gesture::Point => unreachable += usize::from(point(rig, &mut pose, t, duration, &mut look)),
            Gesture::Beat => beat_arms(rig, &mut pose, t, duration),
            Gesture::Reach(h) => unreachable += usize::from(reach(rig, &mut pose, h, t, duration, &mut look)),
            _ => {}
        }
        let chest = rig.world_rotation(&pose, rig.spine[3]);
        let rel = chest.inverse() * look;
        let neck = Quat::IDENTITY.slerp(rel, 0.4);
        pose[rig.neck].rotation = neck;
        pose[rig.head].rotation = (neck.inverse() * rel).normalize();
        (pose, unreachable)
    }

    /// Hips and spine: breathing, the idle's weight shift, and lowering and bending for low
    /// reaches.
    fn set_body(&self, rig: &Rig, pose: &mut [Transform], t: f32) {
        let gesture = self.gesture;
        let breath = (TAU * self.breath_hz * t).sin();
        let shift = if gesture == Gesture::Idle { 0.025 * (TAU * self.shift_hz * t).sin() } else { 0.0 };
        // Body: lowering and bending for low reaches.
        let (drop, back, bend) = match gesture {
            Gesture::Reach(h) => {
                let e = reach_env(t, self.duration);
                let low = ((1.0 - h) / 0.6).clamp(0.0, 1.0);
                (e * (0.34 * low), e * (0.14 * low), e * (1.25 * low + if h > 1.6 { -0.05 } else { 0.12 }))
            }
            _ => (0.0, 0.0, 0.0),
        };
        let root = Vec3::new(shift, self.rest_hips - 0.015 - drop, -back);
        pose[rig.hips] = Transform::from_translation_rotation(
            root,
            Quat::from_rotation_z(-shift * 1.2) * Quat::from_rotation_x(bend * 0.45),
        );
        for (i, &j) in rig.spine.iter().enumerate() {
            let share = [0.2, 0.25, 0.25, 0.3][i];
            pose[j].rotation = Quat::from_rotation_x(bend * 0.55 * share - 0.015 * breath * share)
                * Quat::from_rotation_z(shift * 1.2 * share);
        }
    }

    /// Where the head looks at `t` (world rotation) before the arms' gestures turn it: the
    /// idle's looks around, nods, shakes, the beat's small nods.
    fn head_look(&self, t: f32) -> Quat {
        let duration = self.duration;
        let (mut head_yaw, mut head_pitch) = (0.0f32, 0.04f32);
        match self.gesture {
            Gesture::Idle => {
                head_yaw = 0.25 * (TAU * self.look_hz * t).sin() * ease(t / 1.0) * ease((duration - t) / 1.0);
            }
            Gesture::Nod => {
                let e = envelope(t, 0.3, 0.3, duration - 0.3, 0.4);
                head_pitch += 0.22 * e * (0.5 - 0.5 * (TAU * 1.6 * (t - 0.3)).cos());
            }
            Gesture::Shake => {
                let e = envelope(t, 0.3, 0.3, duration - 0.3, 0.4);
                head_yaw = 0.4 * e * (TAU * 1.8 * (t - 0.3)).sin();
            }
            Gesture::Beat => {
                head_pitch += 0.05 * beat(t, duration);
            }
            _ => {}
        }
        yaw(head_yaw) * Quat::from_rotation_x(head_pitch)
    }
}

/// Generates a standing behavior over `duration` seconds.
#[must_use]
pub fn synthesize(rig: &Rig, gesture: Gesture, duration: f32, rate: f32) -> Synthesized {
    let frames = (duration * rate).round() as usize + 1;
    let standing = Standing::new(rig, gesture, duration);
    let mut poses = Vec::with_capacity(frames);
    let mut unreachable = 0;
    for f in 0..frames {
        let t = f as f32 / rate;
        let (pose, missed) = standing.pose(rig, t);
        unreachable += missed;
        poses.push(pose);
    }
    let contacts = [vec![true; frames], vec![true; frames]];
    Synthesized { poses, contacts, rate, unreachable }
}

/// The envelope of a reach over a clip of `duration` seconds.
fn reach_env(t: f32, duration: f32) -> f32 {
    envelope(t, 0.2, 1.0, duration - 0.2, 1.0)
}

/// The right hand raised and waving, the head turned a little toward it.
fn wave(rig: &Rig, pose: &mut [Transform], t: f32, duration: f32, look: &mut Quat) {
    let right = 1;
    let sg = SIDES[right];
    let e = envelope(t, 0.2, 0.7, duration - 0.2, 0.7);
    let l = &rig.side[right];
    let raised = Quat::from_rotation_x(-0.35) * Quat::from_rotation_z(-sg * -0.25);
    pose[l.upper_arm].rotation = pose[l.upper_arm].rotation.slerp(raised, e);
    let wave = 0.35 * (TAU * 2.2 * t).sin() * ease((t - 0.6) / 0.4) * ease((duration - 0.7 - t) / 0.4);
    let bent = Quat::from_rotation_z(sg * (1.6 + wave)) * Quat::from_rotation_y(-sg * 0.3);
    pose[l.lower_arm].rotation = pose[l.lower_arm].rotation.slerp(bent, e);
    pose[l.twist].rotation = Quat::IDENTITY.slerp(Quat::from_rotation_x(sg * 0.8), e);
    relax_fingers(rig, pose, right, 0.3 * (1.0 - e));
    *look = look.slerp(yaw(-0.15) * Quat::from_rotation_x(0.0), e * 0.5);
}

/// The right arm pointing forward-right (arm IK), index finger out, the head following; true
/// when the hand goal is out of reach.
fn point(rig: &Rig, pose: &mut [Transform], t: f32, duration: f32, look: &mut Quat) -> bool {
    let right = 1;
    let sg = SIDES[right];
    let e = envelope(t, 0.2, 0.6, duration - 0.2, 0.8);
    let chest = rig.world_rotation(pose, rig.side[right].shoulder);
    let shoulder = rig.world_position(pose, rig.side[right].upper_arm);
    let dir = (yaw(-0.35) * Quat::from_rotation_x(-0.1) * Vec3::Z).normalize();
    let rest_wrist = rig.world_position(pose, rig.side[right].hand);
    let goal = rest_wrist.lerp(shoulder + dir * 0.5, e);
    let elbow = chest * Vec3::new(sg * 0.6, -1.0, -0.2);
    let hand = (yaw(-0.35) * Quat::from_rotation_y(-sg * std::f32::consts::FRAC_PI_2)).normalize();
    let rest_hand = rig.world_rotation(pose, rig.side[right].hand);
    let missed = !rig.set_arm_ik(pose, right, goal, elbow, Some(rest_hand.slerp(hand, e)));
    point_fingers(rig, pose, right, e);
    *look = look.slerp(yaw(-0.35), e * 0.7);
    missed
}

/// Both forearms raised and beating.
fn beat_arms(rig: &Rig, pose: &mut [Transform], t: f32, duration: f32) {
    let b = beat(t, duration);
    let e = envelope(t, 0.2, 0.6, duration - 0.2, 0.6);
    for (s, &sgs) in SIDES.iter().enumerate() {
        let l = &rig.side[s];
        let up = Quat::from_rotation_z(sgs * 0.04) * Quat::from_rotation_x(-0.35) * Quat::from_rotation_z(-sgs * 1.15);
        pose[l.upper_arm].rotation = pose[l.upper_arm].rotation.slerp(up, e);
        let fore = Quat::from_rotation_y(-sgs * (1.25 - 0.3 * b)) * Quat::from_rotation_x(sgs * 0.6);
        pose[l.lower_arm].rotation = pose[l.lower_arm].rotation.slerp(fore, e);
    }
}

/// The right hand reaching to a point in front at height `h` (arm IK), the head looking at it;
/// true when the goal is out of reach at the hold.
fn reach(rig: &Rig, pose: &mut [Transform], h: f32, t: f32, duration: f32, look: &mut Quat) -> bool {
    let right = 1;
    let sg = SIDES[right];
    let e = reach_env(t, duration);
    let goal_world = Vec3::new(sg * 0.18, h, 0.42 - (h - 1.2).max(0.0) * 0.3);
    let rest_wrist = rig.world_position(pose, rig.side[right].hand);
    let goal = rest_wrist.lerp(goal_world, e);
    let chest = rig.world_rotation(pose, rig.side[right].shoulder);
    let elbow = chest * Vec3::new(sg * 0.7, -1.0, -0.3);
    // On the way the arm may straighten toward the goal; at the hold it must reach it.
    let missed = !rig.set_arm_ik(pose, right, goal, elbow, None) && e > 0.999;
    relax_fingers(rig, pose, right, 0.3 + 0.4 * e);
    // Look at the goal.
    let head_pos = rig.world_position(pose, rig.head);
    let to = goal_world - head_pos;
    let gaze_yaw = to.x.atan2(to.z);
    let gaze_pitch = (-to.y).atan2(Vec3::new(to.x, 0.0, to.z).length());
    *look = look.slerp(yaw(gaze_yaw) * Quat::from_rotation_x(gaze_pitch * 0.8), e);
    missed
}

/// Beat strokes: quick downward strokes every 0.6 s between 0.8 s and the last 0.8 s.
fn beat(t: f32, duration: f32) -> f32 {
    if t < 0.8 || t > duration - 0.8 {
        return 0.0;
    }
    let u = ((t - 0.8) / 0.6).fract();
    // Fast stroke down then slower recovery.
    if u < 0.3 { ease(u / 0.3) } else { 1.0 - ease((u - 0.3) / 0.7) }
}

/// Index finger straight, the others curled, by `e`.
fn point_fingers(rig: &Rig, pose: &mut [Transform], s: usize, e: f32) {
    let sg = SIDES[s];
    for &(j, finger, _) in &rig.side[s].fingers {
        let target = match finger {
            1 => Quat::IDENTITY,
            0 => Quat::from_rotation_y(-sg * 0.4) * Quat::from_rotation_z(-sg * 0.3),
            _ => Quat::from_rotation_z(-sg * 1.2),
        };
        pose[j].rotation = pose[j].rotation.slerp(target, e);
    }
}
