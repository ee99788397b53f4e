//! Locomotion: walk, jog and run at a speed and turn rate, forward, backward or sideways, with
//! optional start from standing and stop to standing.
//!
//! 1. The root path: heading `θ(t) = ∫ω`, position `P(t) = ∫ v(t) yaw(θ) d`, where `d` is the
//!    direction of travel in the body frame and `v(t)` eases in and out for starts and stops.
//! 2. Footsteps: the gait phase `φ` advances one cycle per stride; each foot is in stance for the
//!    duty factor `β` of the cycle (right half a cycle after left). A foot plants where the root
//!    is at its mid-stance time, offset sideways by the hip width, turned to the heading there.
//!    Stances before a start or after a stop use the standing positions; stances on the same spot
//!    merge, so a standing foot never lifts.
//! 3. Feet: during stance the foot is fixed; in forward gaits the heel peels off about the ball
//!    of the foot at the end of stance (the ball stays fixed). Swing goes from lift to landing
//!    with a minimum-jerk ease and a lift bump.
//! 4. The pelvis: yaw oscillation, roll and sideways sway with the steps, forward lean with
//!    speed; its height follows an inverted-pendulum bob (walk) or a compression at mid-stance
//!    (run), capped so every planted ankle stays within reach, and smoothed.
//! 5. Two-bone leg IK to the ankle goals (knees toward the toes), spine counter-rotation, head
//!    stabilised toward the heading, arms swinging against the legs, fingers relaxed.

use std::f32::consts::TAU;

use glam::{Quat, Vec3};

use super::{
    Synthesized,
    rig::{Rig, SIDES, bump, ease, yaw},
};
use crate::math::Transform;

/// Direction of travel relative to the facing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Direction {
    /// Walking where the character faces.
    Forward,
    /// Walking backward.
    Backward,
    /// Stepping to the character's left.
    StrafeLeft,
    /// Stepping to the character's right.
    StrafeRight,
}

impl Direction {
    fn vector(self) -> Vec3 {
        match self {
            Self::Forward => Vec3::Z,
            Self::Backward => -Vec3::Z,
            Self::StrafeLeft => Vec3::X,
            Self::StrafeRight => -Vec3::X,
        }
    }
}

/// Parameters of a locomotion clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Locomotion {
    /// Travel speed, metres per second.
    pub speed: f32,
    /// Turn rate, radians per second (positive turns left).
    pub turn_rate: f32,
    /// Direction of travel.
    pub direction: Direction,
    /// Gait cycles at full speed.
    pub cycles: u32,
    /// Starts from standing.
    pub start: bool,
    /// Stops to standing.
    pub stop: bool,
}

/// Gait constants derived from the speed.
#[derive(Clone, Copy, Debug)]
struct Gait {
    period: f32,
    duty: f32,
    running: bool,
    lift: f32,
    lean: f32,
    arm_swing: f32,
    elbow: f32,
    pelvis_yaw: f32,
    sway: f32,
    bob: f32,
    drop: f32,
    heel_off: f32,
}

fn gait(speed: f32, direction: Direction, rate: f32) -> Gait {
    let v = speed.max(0.1);
    let forward = direction == Direction::Forward;
    let (cadence, duty, running) = if !forward {
        (1.6 + 0.3 * v, 0.64, false)
    } else if v < 1.9 {
        (1.3 + 0.5 * v, 0.62 - 0.03 * v, false)
    } else if v < 2.7 {
        (2.45 + 0.12 * v, 0.42, true)
    } else {
        (2.5 + 0.12 * v, 0.36, true)
    };
    // A whole number of frames per cycle, so cycles loop exactly.
    let period = ((2.0 / cadence) * rate).round().max(8.0) / rate;
    let k = (v / 3.0).min(1.0);
    Gait {
        period,
        duty,
        running,
        lift: if running { 0.10 + 0.04 * k } else { 0.05 + 0.03 * k },
        lean: if forward {
            0.04 + 0.16 * k
        } else if direction == Direction::Backward {
            -0.04
        } else {
            0.0
        },
        arm_swing: if forward {
            0.18 + 0.25 * k
        } else if direction == Direction::Backward {
            0.2
        } else {
            0.05
        },
        elbow: if running { 1.4 } else { 0.2 + 0.3 * k },
        pelvis_yaw: if forward { 0.07 + 0.05 * k } else { 0.03 },
        sway: if running { 0.01 } else { 0.025 - 0.008 * k },
        bob: if running { 0.03 } else { 0.015 },
        drop: if running { 0.05 + 0.02 * k } else { 0.02 },
        heel_off: if forward { 0.30 + 0.2 * k } else { 0.0 },
    }
}

/// One stance of one foot.
#[derive(Clone, Copy, Debug)]
struct Stance {
    on: f32,
    off: f32,
    /// Ankle position when flat (world).
    ankle: Vec3,
    /// Heading of the foot.
    yaw: f32,
    /// Heel-off angle reached at lift (0 for standing stances).
    heel_off: f32,
}

/// The root path sampled on a fine grid.
struct Path {
    t0: f32,
    dt: f32,
    pos: Vec<Vec3>,
    heading: Vec<f32>,
    speed: Vec<f32>,
}

impl Path {
    fn at(&self, t: f32) -> (Vec3, f32, f32) {
        let x = ((t - self.t0) / self.dt).max(0.0);
        let i = (x.floor() as usize).min(self.pos.len() - 2);
        let f = (x - i as f32).clamp(0.0, 1.0);
        (
            self.pos[i].lerp(self.pos[i + 1], f),
            self.heading[i] + (self.heading[i + 1] - self.heading[i]) * f,
            self.speed[i] + (self.speed[i + 1] - self.speed[i]) * f,
        )
    }
}

/// Generates the clip's frames.
#[must_use]
pub fn synthesize(rig: &Rig, spec: &Locomotion, rate: f32) -> Synthesized {
    let g = gait(spec.speed, spec.direction, rate);
    let t_period = g.period;
    let cycles = spec.cycles.max(1) as f32;
    // Timeline.
    let stand_before = if spec.start { 0.6 } else { 0.0 };
    let ramp = (spec.speed * 0.6).clamp(0.8, 1.6);
    let start_gait = stand_before;
    let moving_full = cycles * t_period;
    let t_stop_begin = stand_before + if spec.start { ramp } else { 0.0 } + moving_full;
    let t_stop_end = t_stop_begin + ramp;
    let speed_at = |t: f32| -> f32 {
        let mut k = 1.0;
        if spec.start {
            k *= ease((t - start_gait) / ramp);
        }
        if spec.stop {
            k *= 1.0 - ease((t - t_stop_begin) / ramp);
        }
        spec.speed * k
    };
    // Phase: right foot lifts exactly at the start of the gait.
    let phi0 = if spec.start { g.duty - 0.5 } else { 0.0 };
    let phase = |t: f32| phi0 + (t - start_gait) / t_period;
    let time_of_phase = |p: f32| start_gait + (p - phi0) * t_period;

    let provisional_end = if spec.stop { t_stop_end + 2.0 * t_period } else { t_stop_begin };
    // Path over a padded range (stances near the ends need it).
    let pad = 2.0 * t_period;
    let dt = 1.0 / (rate * 4.0);
    let steps = ((provisional_end + 2.0 * pad) / dt).ceil() as usize + 2;
    let dir = spec.direction.vector();
    let (mut pos, mut heading, mut speed) = (Vec::with_capacity(steps), Vec::with_capacity(steps), Vec::new());
    // Integrate forward from t = 0 and backward for the padding before it.
    let back = (pad / dt).ceil() as usize;
    let mut p = Vec3::ZERO;
    let mut h = 0.0f32;
    let mut before = Vec::with_capacity(back);
    for i in 1..=back {
        let t = -(i as f32) * dt;
        let v = speed_at(t);
        let w = spec.turn_rate * v / spec.speed.max(1e-3);
        h -= w * dt;
        p -= yaw(h) * dir * v * dt;
        before.push((p, h, v));
    }
    for &(bp, bh, bv) in before.iter().rev() {
        pos.push(bp);
        heading.push(bh);
        speed.push(bv);
    }
    p = Vec3::ZERO;
    h = 0.0;
    for i in 0..steps {
        let t = i as f32 * dt;
        let v = speed_at(t);
        pos.push(p);
        heading.push(h);
        speed.push(v);
        let w = spec.turn_rate * v / spec.speed.max(1e-3);
        p += yaw(h + 0.5 * w * dt) * dir * v * dt;
        h += w * dt;
    }
    let path = Path { t0: -(back as f32) * dt, dt, pos, heading, speed };

    // Footsteps.
    let ankle_h = rig.ankle_height();
    let foot_z = rig.skeleton.rest_positions()[rig.side[0].foot].z;
    let plant_at = |s: usize, t: f32| -> (Vec3, f32) {
        let (p, h, _) = path.at(t);
        let w = rig.hip_offset(s).x;
        let a = p + yaw(h) * Vec3::new(w, 0.0, foot_z);
        (Vec3::new(a.x, ankle_h, a.z), h)
    };
    let t_lo = -pad;
    let t_hi = provisional_end + pad;
    let mut stances: [Vec<Stance>; 2] = [Vec::new(), Vec::new()];
    for (s, list) in stances.iter_mut().enumerate() {
        let offset = if s == 0 { 0.0 } else { 0.5 };
        let k_lo = (phase(t_lo) - offset).floor() as i64 - 1;
        let k_hi = (phase(t_hi) - offset).ceil() as i64 + 1;
        for k in k_lo..=k_hi {
            let on = time_of_phase(k as f32 + offset);
            let off = time_of_phase(k as f32 + offset + g.duty);
            let mid = time_of_phase(k as f32 + offset + g.duty * 0.5);
            let (ankle, yaw_s) = if spec.start && on < start_gait - 1e-4 {
                plant_at(s, 0.0)
            } else if spec.stop && mid >= t_stop_end {
                plant_at(s, t_stop_end)
            } else {
                plant_at(s, mid)
            };
            let st = Stance { on, off, ankle, yaw: yaw_s, heel_off: 0.0 };
            match list.last_mut() {
                Some(last) if last.ankle.distance(st.ankle) < 1e-5 && (last.yaw - st.yaw).abs() < 1e-5 => {
                    last.off = st.off;
                }
                _ => list.push(st),
            }
        }
        // Heel-off before each real step, scaled by the step's length.
        let stride = spec.speed * t_period;
        for i in 0..list.len().saturating_sub(1) {
            let d = list[i + 1].ankle - list[i].ankle;
            let ahead = d.dot(yaw(list[i].yaw) * Vec3::Z).max(0.0);
            list[i].heel_off = g.heel_off * (ahead / stride.max(1e-3)).min(1.0);
        }
    }
    // Standing ends once both feet are on their final spot (plus a hold).
    let duration = if spec.stop {
        let settle = stances.iter().filter_map(|l| l.last().map(|s| s.on)).fold(0.0f32, f32::max);
        settle.max(t_stop_end) + 0.6
    } else {
        t_stop_begin
    };
    let frames = (duration * rate).round() as usize + 1;

    // Foot goals per time.
    let toes_off = rig.offset[rig.side[0].toes];
    let foot_state = |s: usize, t: f32| -> (Vec3, Quat, Quat, bool) {
        let list = &stances[s];
        let i = list.partition_point(|st| st.on <= t);
        // `i - 1` is the last stance that began at or before t.
        if i == 0 {
            let st = &list[0];
            return (st.ankle, yaw(st.yaw), yaw(st.yaw), true);
        }
        let st = &list[i - 1];
        let flat = yaw(st.yaw);
        // Ankle where the heel-off leaves it at lift.
        let lift_ankle = |st: &Stance| {
            let r = yaw(st.yaw) * Quat::from_rotation_x(st.heel_off);
            st.ankle + yaw(st.yaw) * toes_off - r * toes_off
        };
        if t <= st.off || i >= list.len() {
            // Stance: flat, then the heel peels off about the ball.
            let peel_start = st.off - (st.off - st.on) * 0.35;
            let u = ((t - peel_start) / (st.off - peel_start).max(1e-4)).clamp(0.0, 1.0);
            let a = st.heel_off * ease(u);
            if a <= 0.0 {
                return (st.ankle, flat, flat, true);
            }
            let r = flat * Quat::from_rotation_x(a);
            let ball = st.ankle + flat * toes_off;
            return (ball - r * toes_off, r, flat, true);
        }
        // Swing to the next stance.
        let next = &list[i];
        let u = (t - st.off) / (next.on - st.off).max(1e-4);
        let e = ease(u);
        let lift_ankle = lift_ankle(st);
        let span = lift_ankle.distance(next.ankle);
        let height = g.lift * (span / (spec.speed * t_period * 0.5).max(0.2)).min(1.0);
        let ankle = lift_ankle.lerp(next.ankle, e) + Vec3::Y * height * bump(u);
        let yaw_u = st.yaw + (next.yaw - st.yaw) * e;
        let pitch = st.heel_off * (1.0 - ease(u * 1.6)) - 0.15 * bump(u);
        let r = yaw(yaw_u) * Quat::from_rotation_x(pitch);
        // Toes follow the foot, bent at lift and straightening during swing.
        let toes_bend = -st.heel_off * (1.0 - ease(u * 2.0));
        let toes = r * Quat::from_rotation_x(toes_bend);
        (ankle, r, toes, false)
    };

    // Pass 1: everything but the pelvis height, and the height cap from the planted ankles.
    let first = -(pad * rate).round() as i64;
    let last = frames as i64 - 1 + (pad * rate).round() as i64;
    let n_all = (last - first + 1) as usize;
    let (l1, l2) = rig.leg_lengths();
    let reach = (l1 + l2) * 0.985;
    let rest_hips = rig.offset[rig.hips].y;
    let mut pelvis = Vec::with_capacity(n_all);
    let mut height = Vec::with_capacity(n_all);
    let mut cap = Vec::with_capacity(n_all);
    for fi in first..=last {
        let t = fi as f32 / rate;
        let (p, h, v) = path.at(t);
        let amp = (v / spec.speed.max(1e-3)).clamp(0.0, 1.0);
        let ph = phase(t);
        let c = (TAU * ph).cos();
        let sw = (TAU * (ph - 0.05)).sin();
        let rot = yaw(h - g.pelvis_yaw * c * amp)
            * Quat::from_rotation_x(g.lean * 0.6 * amp)
            * Quat::from_rotation_z(0.04 * sw * amp);
        let side = yaw(h) * Vec3::X * (g.sway * sw * amp);
        let root_xz = p + side;
        let mid = g.duty * 0.5;
        let bob = (2.0 * TAU * (ph - mid)).cos();
        let nominal =
            rest_hips - g.drop * amp - 0.01 * (1.0 - amp) + if g.running { -g.bob * bob } else { g.bob * bob } * amp;
        let mut limit = f32::INFINITY;
        for s in 0..2 {
            let (ankle, _, _, planted) = foot_state(s, t);
            let hip = rot * rig.hip_offset(s);
            let d = Vec3::new(root_xz.x + hip.x - ankle.x, 0.0, root_xz.z + hip.z - ankle.z).length();
            let r = if planted { reach } else { reach * 1.01 };
            if d < r {
                limit = limit.min(ankle.y + (r * r - d * d).sqrt() - hip.y);
            } else {
                limit = limit.min(ankle.y - hip.y);
            }
        }
        pelvis.push((root_xz, rot));
        height.push(nominal);
        cap.push(limit);
    }
    // Soft minimum with the cap, then smooth, repeating so the result stays under the cap.
    let mut y: Vec<f32> = height.iter().zip(&cap).map(|(&a, &b)| soft_min(a, b, 0.012)).collect();
    let sigma = rate * 0.035;
    for _ in 0..6 {
        y = smooth(&y, sigma);
        for (yi, &c) in y.iter_mut().zip(&cap) {
            *yi = soft_min(*yi, c, 0.004);
        }
    }
    y = smooth(&y, sigma * 0.5);

    // Pass 2: poses.
    let skeleton = &rig.skeleton;
    let mut poses = Vec::with_capacity(frames);
    let mut contacts = [Vec::with_capacity(frames), Vec::with_capacity(frames)];
    let mut unreachable = 0usize;
    let back_walk = spec.direction == Direction::Backward;
    for f in 0..frames {
        let k = f + (pad * rate).round() as usize;
        let t = f as f32 / rate;
        let (_, h, v) = path.at(t);
        let amp = (v / spec.speed.max(1e-3)).clamp(0.0, 1.0);
        let ph = phase(t);
        let mut pose: Vec<Transform> = skeleton.rest_local().to_vec();
        let (root_xz, rot) = pelvis[k];
        pose[rig.hips] = Transform::from_translation_rotation(Vec3::new(root_xz.x, y[k], root_xz.z), rot);
        // Spine: counter-rotate the pelvis yaw, take back most of the lean and the roll.
        let c = (TAU * ph).cos();
        let sw = (TAU * (ph - 0.05)).sin();
        let spine_yaw = g.pelvis_yaw * c * amp * 1.7;
        let spine_pitch = -g.lean * 0.25 * amp;
        let spine_roll = -0.04 * sw * amp;
        let breath = 0.01 * (TAU * 0.3 * t).sin();
        for (i, &j) in rig.spine.iter().enumerate() {
            let share = [0.2, 0.25, 0.25, 0.3][i];
            pose[j].rotation = yaw(spine_yaw * share)
                * Quat::from_rotation_x(spine_pitch * share + breath * share)
                * Quat::from_rotation_z(spine_roll * share);
        }
        // Head toward the heading, looking a little into the turn.
        let look = yaw(h + spec.turn_rate * 0.25 * amp) * Quat::from_rotation_x(0.06);
        let chest = rig.world_rotation(&pose, rig.spine[3]);
        let rel = chest.inverse() * look;
        let neck = Quat::IDENTITY.slerp(rel, 0.45);
        pose[rig.neck].rotation = neck;
        pose[rig.head].rotation = (neck.inverse() * rel).normalize();
        // Legs.
        for (s, list) in contacts.iter_mut().enumerate() {
            let (ankle, foot_rot, toes_rot, planted) = foot_state(s, t);
            let knee = foot_rot * Vec3::Z;
            let knee = Vec3::new(knee.x, 0.0, knee.z).normalize_or_zero();
            if !rig.set_leg(&mut pose, s, ankle, knee, foot_rot, toes_rot) && planted {
                unreachable += 1;
            }
            list.push(planted);
        }
        // Arms swing against the legs.
        for (s, &sg) in SIDES.iter().enumerate() {
            let l = &rig.side[s];
            let swing = -sg * g.arm_swing * c * amp * if back_walk { -1.0 } else { 1.0 };
            let down = if g.running { 1.15 } else { 1.25 };
            let elbow = g.elbow * (0.6 + 0.4 * amp) + 0.25 * swing.max(0.0) + 0.15;
            pose[l.shoulder].rotation = Quat::from_rotation_z(-sg * 0.04);
            pose[l.upper_arm].rotation =
                Quat::from_rotation_z(sg * 0.04) * Quat::from_rotation_x(-swing) * Quat::from_rotation_z(-sg * down);
            pose[l.lower_arm].rotation = Quat::from_rotation_y(-sg * elbow);
            pose[l.hand].rotation = Quat::from_rotation_z(-sg * 0.1);
            relax_fingers(rig, &mut pose, s, if g.running { 0.8 } else { 0.3 });
        }
        poses.push(pose);
    }
    Synthesized { poses, contacts, rate, unreachable }
}

/// Curls the fingers of a side by `amount` (0 open .. 1 fist).
pub fn relax_fingers(rig: &Rig, pose: &mut [Transform], s: usize, amount: f32) {
    let sg = SIDES[s];
    for &(j, finger, seg) in &rig.side[s].fingers {
        pose[j].rotation = if finger == 0 {
            Quat::from_rotation_y(-sg * 0.3 * amount) * Quat::from_rotation_z(-sg * 0.15 * amount)
        } else {
            let base = [0.35, 0.45, 0.3][seg] + 0.04 * finger as f32;
            Quat::from_rotation_z(-sg * (0.2 + base * amount * 2.0))
        };
    }
}

fn soft_min(a: f32, b: f32, k: f32) -> f32 {
    // Polynomial smooth minimum: equals min(a, b) when they differ by more than k.
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

fn smooth(y: &[f32], sigma: f32) -> Vec<f32> {
    if sigma < 0.5 {
        return y.to_vec();
    }
    let r = (sigma * 3.0).ceil() as i64;
    let w: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let n = y.len() as i64;
    (0..n)
        .map(|i| {
            let (mut s, mut ws) = (0.0, 0.0);
            for (k, &wk) in (-r..=r).zip(&w) {
                let j = (i + k).clamp(0, n - 1);
                s += y[j as usize] * wk;
                ws += wk;
            }
            s / ws
        })
        .collect()
}
