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

/// The clip's timeline: standing before the start, the speed ramps of a start and a stop, and
/// the gait phase over time.
struct Timeline {
    /// Travel speed at full gait (the spec's).
    speed: f32,
    start: bool,
    stop: bool,
    /// Gait cycle, seconds.
    period: f32,
    /// Length of a start's or a stop's speed ramp, seconds.
    ramp: f32,
    /// When the gait begins (after standing, for a start).
    start_gait: f32,
    /// When the stop's ramp begins and ends (the clip's end without a stop).
    t_stop_begin: f32,
    t_stop_end: f32,
    /// Phase at `start_gait`.
    phi0: f32,
    /// The clip's end before the final settle is known.
    provisional_end: f32,
    /// Padding either side of the clip over which the path and stances are planned.
    pad: f32,
}

impl Timeline {
    /// The timeline of a clip of `spec` in gait `g`.
    fn new(spec: &Locomotion, g: &Gait) -> Self {
        let t_period = g.period;
        let cycles = spec.cycles.max(1) as f32;
        let stand_before = if spec.start { 0.6 } else { 0.0 };
        let ramp = (spec.speed * 0.6).clamp(0.8, 1.6);
        let start_gait = stand_before;
        let moving_full = cycles * t_period;
        let t_stop_begin = stand_before + if spec.start { ramp } else { 0.0 } + moving_full;
        let t_stop_end = t_stop_begin + ramp;
        // Phase: right foot lifts exactly at the start of the gait.
        let phi0 = if spec.start { g.duty - 0.5 } else { 0.0 };
        let provisional_end = if spec.stop { t_stop_end + 2.0 * t_period } else { t_stop_begin };
        let pad = 2.0 * t_period;
        Self {
            speed: spec.speed,
            start: spec.start,
            stop: spec.stop,
            period: t_period,
            ramp,
            start_gait,
            t_stop_begin,
            t_stop_end,
            phi0,
            provisional_end,
            pad,
        }
    }

    /// Travel speed at `t`, eased in by a start and out by a stop.
    fn speed_at(&self, t: f32) -> f32 {
        let mut k = 1.0;
        if self.start {
            k *= ease((t - self.start_gait) / self.ramp);
        }
        if self.stop {
            k *= 1.0 - ease((t - self.t_stop_begin) / self.ramp);
        }
        self.speed * k
    }

    /// Gait phase at `t` (cycles).
    fn phase(&self, t: f32) -> f32 {
        self.phi0 + (t - self.start_gait) / self.period
    }

    /// Time at gait phase `p`.
    fn time_of_phase(&self, p: f32) -> f32 {
        self.start_gait + (p - self.phi0) * self.period
    }
}

/// The root path over the padded timeline: integrated forward from t = 0 and backward for the
/// padding before it, on a grid four times finer than the frames.
fn integrate_path(spec: &Locomotion, tl: &Timeline, rate: f32) -> Path {
    let pad = tl.pad;
    let dt = 1.0 / (rate * 4.0);
    let steps = ((tl.provisional_end + 2.0 * pad) / dt).ceil() as usize + 2;
    let dir = spec.direction.vector();
    let (mut pos, mut heading, mut speed) = (Vec::with_capacity(steps), Vec::with_capacity(steps), Vec::new());
    let back = (pad / dt).ceil() as usize;
    let mut p = Vec3::ZERO;
    let mut h = 0.0f32;
    let mut before = Vec::with_capacity(back);
    for i in 1..=back {
        let t = -(i as f32) * dt;
        let v = tl.speed_at(t);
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
        let v = tl.speed_at(t);
        pos.push(p);
        heading.push(h);
        speed.push(v);
        let w = spec.turn_rate * v / spec.speed.max(1e-3);
        p += yaw(h + 0.5 * w * dt) * dir * v * dt;
        h += w * dt;
    }
    Path { t0: -(back as f32) * dt, dt, pos, heading, speed }
}

/// Footsteps of both feet over the padded timeline: a stance per cycle, planted where the root
/// is at mid-stance (standing spots before a start and after a stop, merged when on the same
/// spot), each with the heel-off of the step after it.
fn plan_stances(rig: &Rig, spec: &Locomotion, g: &Gait, tl: &Timeline, path: &Path) -> [Vec<Stance>; 2] {
    let ankle_h = rig.ankle_height();
    let foot_z = rig.skeleton.rest_positions()[rig.side[0].foot].z;
    let plant_at = |s: usize, t: f32| -> (Vec3, f32) {
        let (p, h, _) = path.at(t);
        let w = rig.hip_offset(s).x;
        let a = p + yaw(h) * Vec3::new(w, 0.0, foot_z);
        (Vec3::new(a.x, ankle_h, a.z), h)
    };
    let t_lo = -tl.pad;
    let t_hi = tl.provisional_end + tl.pad;
    let mut stances: [Vec<Stance>; 2] = [Vec::new(), Vec::new()];
    for (s, list) in stances.iter_mut().enumerate() {
        let offset = if s == 0 { 0.0 } else { 0.5 };
        let k_lo = (tl.phase(t_lo) - offset).floor() as i64 - 1;
        let k_hi = (tl.phase(t_hi) - offset).ceil() as i64 + 1;
        for k in k_lo..=k_hi {
            let on = tl.time_of_phase(k as f32 + offset);
            let off = tl.time_of_phase(k as f32 + offset + g.duty);
            let mid = tl.time_of_phase(k as f32 + offset + g.duty * 0.5);
            let (ankle, yaw_s) = if spec.start && on < tl.start_gait - 1e-4 {
                plant_at(s, 0.0)
            } else if spec.stop && mid >= tl.t_stop_end {
                plant_at(s, tl.t_stop_end)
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
        set_heel_offs(list, g, spec.speed * tl.period);
    }
    stances
}

/// Heel-off before each real step, scaled by the step's length against the `stride`.
fn set_heel_offs(list: &mut [Stance], g: &Gait, stride: f32) {
    for i in 0..list.len().saturating_sub(1) {
        let d = list[i + 1].ankle - list[i].ankle;
        let ahead = d.dot(yaw(list[i].yaw) * Vec3::Z).max(0.0);
        list[i].heel_off = g.heel_off * (ahead / stride.max(1e-3)).min(1.0);
    }
}

/// The clip's length, seconds: with a stop, standing ends once both feet are on their final
/// spot (plus a hold).
fn clip_duration(spec: &Locomotion, tl: &Timeline, stances: &[Vec<Stance>; 2]) -> f32 {
    if spec.stop {
        let settle = stances.iter().filter_map(|l| l.last().map(|s| s.on)).fold(0.0f32, f32::max);
        settle.max(tl.t_stop_end) + 0.6
    } else {
        tl.t_stop_begin
    }
}

/// Where a foot is at a time: ankle position, foot and toes rotations (world), and whether it
/// is planted.
type FootGoal = (Vec3, Quat, Quat, bool);

/// The feet over the clip: their stances and what shapes their swings.
struct Feet<'a> {
    stances: &'a [Vec<Stance>; 2],
    /// Offset of the toes from the ankle (rest, local).
    toes_off: Vec3,
    /// Swing lift at a full step, metres.
    lift: f32,
    /// Travel speed and gait cycle, which size a full step.
    speed: f32,
    period: f32,
}

impl Feet<'_> {
    /// The goal of foot `s` at `t`: before its first stance, on it; in a stance, fixed (the heel
    /// peeling off about the ball at its end); between stances, swinging to the next.
    fn state(&self, s: usize, t: f32) -> FootGoal {
        let list = &self.stances[s];
        let i = list.partition_point(|st| st.on <= t);
        // `i - 1` is the last stance that began at or before t.
        if i == 0 {
            let st = &list[0];
            return (st.ankle, yaw(st.yaw), yaw(st.yaw), true);
        }
        let st = &list[i - 1];
        if t <= st.off || i >= list.len() {
            return self.stance(st, t);
        }
        self.swing(st, &list[i], t)
    }

    /// In stance: flat, then the heel peels off about the ball.
    fn stance(&self, st: &Stance, t: f32) -> FootGoal {
        let toes_off = self.toes_off;
        let flat = yaw(st.yaw);
        let peel_start = st.off - (st.off - st.on) * 0.35;
        let u = ((t - peel_start) / (st.off - peel_start).max(1e-4)).clamp(0.0, 1.0);
        let a = st.heel_off * ease(u);
        if a <= 0.0 {
            return (st.ankle, flat, flat, true);
        }
        let r = flat * Quat::from_rotation_x(a);
        let ball = st.ankle + flat * toes_off;
        (ball - r * toes_off, r, flat, true)
    }

    /// In swing from stance `st` to `next`: from where the heel-off left the ankle at lift to
    /// the landing, with a lift bump; the toes bent at lift and straightening.
    fn swing(&self, st: &Stance, next: &Stance, t: f32) -> FootGoal {
        let toes_off = self.toes_off;
        let u = (t - st.off) / (next.on - st.off).max(1e-4);
        let e = ease(u);
        // Ankle where the heel-off leaves it at lift.
        let lift_ankle = {
            let r = yaw(st.yaw) * Quat::from_rotation_x(st.heel_off);
            st.ankle + yaw(st.yaw) * toes_off - r * toes_off
        };
        let span = lift_ankle.distance(next.ankle);
        let height = self.lift * (span / (self.speed * self.period * 0.5).max(0.2)).min(1.0);
        let ankle = lift_ankle.lerp(next.ankle, e) + Vec3::Y * height * bump(u);
        let yaw_u = st.yaw + (next.yaw - st.yaw) * e;
        let pitch = st.heel_off * (1.0 - ease(u * 1.6)) - 0.15 * bump(u);
        let r = yaw(yaw_u) * Quat::from_rotation_x(pitch);
        // Toes follow the foot, bent at lift and straightening during swing.
        let toes_bend = -st.heel_off * (1.0 - ease(u * 2.0));
        let toes = r * Quat::from_rotation_x(toes_bend);
        (ankle, r, toes, false)
    }
}

/// The pelvis over the padded frames (pass 1): its ground position and rotation, its nominal
/// height, and the height cap that keeps every planted ankle within reach.
struct Pelvis {
    pelvis: Vec<(Vec3, Quat)>,
    height: Vec<f32>,
    cap: Vec<f32>,
}

/// Pass 1: everything but the pelvis height, and the height cap from the planted ankles, for
/// frames `first..=last` (padded either side of the clip).
fn pelvis_pass(
    rig: &Rig,
    spec: &Locomotion,
    g: &Gait,
    (tl, path, feet): (&Timeline, &Path, &Feet),
    (first, last): (i64, i64),
    rate: f32,
) -> Pelvis {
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
        let ph = tl.phase(t);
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
        let limit = height_cap(rig, feet, t, (root_xz, rot), reach);
        pelvis.push((root_xz, rot));
        height.push(nominal);
        cap.push(limit);
    }
    Pelvis { pelvis, height, cap }
}

/// The highest the pelvis may be at `t` (placed at `root_xz`, turned by `rot`) with both
/// ankles within `reach` of their hips (a swinging foot a little more).
fn height_cap(rig: &Rig, feet: &Feet, t: f32, (root_xz, rot): (Vec3, Quat), reach: f32) -> f32 {
    let mut limit = f32::INFINITY;
    for s in 0..2 {
        let (ankle, _, _, planted) = feet.state(s, t);
        let hip = rot * rig.hip_offset(s);
        let d = Vec3::new(root_xz.x + hip.x - ankle.x, 0.0, root_xz.z + hip.z - ankle.z).length();
        let r = if planted { reach } else { reach * 1.01 };
        if d < r {
            limit = limit.min(ankle.y + (r * r - d * d).sqrt() - hip.y);
        } else {
            limit = limit.min(ankle.y - hip.y);
        }
    }
    limit
}

/// The pelvis height: a soft minimum with the cap, then smoothed, repeating so the result
/// stays under the cap.
fn pelvis_height(height: &[f32], cap: &[f32], rate: f32) -> Vec<f32> {
    let mut y: Vec<f32> = height.iter().zip(cap).map(|(&a, &b)| soft_min(a, b, 0.012)).collect();
    let sigma = rate * 0.035;
    for _ in 0..6 {
        y = smooth(&y, sigma);
        for (yi, &c) in y.iter_mut().zip(cap) {
            *yi = soft_min(*yi, c, 0.004);
        }
    }
    smooth(&y, sigma * 0.5)
}

/// Generates the clip's frames.
#[must_use]
pub fn synthesize(rig: &Rig, spec: &Locomotion, rate: f32) -> Synthesized {
    let g = gait(spec.speed, spec.direction, rate);
    let tl = Timeline::new(spec, &g);
    let pad = tl.pad;
    let path = integrate_path(spec, &tl, rate);
    let stances = plan_stances(rig, spec, &g, &tl, &path);
    let duration = clip_duration(spec, &tl, &stances);
    let frames = (duration * rate).round() as usize + 1;
    let feet = Feet {
        stances: &stances,
        toes_off: rig.offset[rig.side[0].toes],
        lift: g.lift,
        speed: spec.speed,
        period: tl.period,
    };
    let first = -(pad * rate).round() as i64;
    let last = frames as i64 - 1 + (pad * rate).round() as i64;
    let Pelvis { pelvis, height, cap } = pelvis_pass(rig, spec, &g, (&tl, &path, &feet), (first, last), rate);
    let y = pelvis_height(&height, &cap, rate);

    // Pass 2: poses.
    let mut poses = Vec::with_capacity(frames);
    let mut contacts = [Vec::with_capacity(frames), Vec::with_capacity(frames)];
    let mut unreachable = 0usize;
    for f in 0..frames {
        let k = f + (pad * rate).round() as usize;
        let t = f as f32 / rate;
        let (_, h, v) = path.at(t);
        let amp = (v / spec.speed.max(1e-3)).clamp(0.0, 1.0);
        let ph = tl.phase(t);
        let mut pose: Vec<Transform> = rig.skeleton.rest_local().to_vec();
        let (root_xz, rot) = pelvis[k];
        pose[rig.hips] = Transform::from_translation_rotation(Vec3::new(root_xz.x, y[k], root_xz.z), rot);
        let c = (TAU * ph).cos();
        set_spine(rig, &mut pose, &g, (ph, c, amp), t);
        set_head(rig, &mut pose, h + spec.turn_rate * 0.25 * amp);
        // Legs.
        for (s, list) in contacts.iter_mut().enumerate() {
            let (ankle, foot_rot, toes_rot, planted) = feet.state(s, t);
            let knee = foot_rot * Vec3::Z;
            let knee = Vec3::new(knee.x, 0.0, knee.z).normalize_or_zero();
            if !rig.set_leg(&mut pose, s, ankle, knee, foot_rot, toes_rot) && planted {
                unreachable += 1;
            }
            list.push(planted);
        }
        swing_arms(rig, &mut pose, &g, (c, amp), spec.direction == Direction::Backward);
        poses.push(pose);
    }
    Synthesized { poses, contacts, rate, unreachable }
}

/// Spine: counter-rotate the pelvis yaw, take back most of the lean and the roll, and breathe
/// (`ph` the gait phase, `c` the cosine of its angle, `amp` the share of full speed).
fn set_spine(rig: &Rig, pose: &mut [Transform], g: &Gait, (ph, c, amp): (f32, f32, f32), t: f32) {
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
}

/// Head toward the heading `look_yaw` (the heading, a little into the turn), tipped slightly
/// down, shared between neck and head.
fn set_head(rig: &Rig, pose: &mut [Transform], look_yaw: f32) {
    let look = yaw(look_yaw) * Quat::from_rotation_x(0.06);
    let chest = rig.world_rotation(pose, rig.spine[3]);
    let rel = chest.inverse() * look;
    let neck = Quat::IDENTITY.slerp(rel, 0.45);
    pose[rig.neck].rotation = neck;
    pose[rig.head].rotation = (neck.inverse() * rel).normalize();
}

/// Arms swing against the legs (`c` the cosine of the phase angle, `amp` the share of full
/// speed; mirrored walking backward), fingers relaxed.
fn swing_arms(rig: &Rig, pose: &mut [Transform], g: &Gait, (c, amp): (f32, f32), back_walk: bool) {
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
        relax_fingers(rig, pose, s, if g.running { 0.8 } else { 0.3 });
    }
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
