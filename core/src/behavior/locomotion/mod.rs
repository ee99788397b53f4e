//! Locomotion controller (issue [8]): walk a character to a point by blending its walking clips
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

use glam::{Mat4, Quat, Vec3};

use crate::{
    frame::CoordinateFrame,
    mapping::{JointMap, bone},
    math::Transform,
    metrics,
    motion::Clip,
    retarget::{self, RetargetOptions, Retargeter, footplant, world_fk, world_from_model},
    skeleton::Skeleton,
};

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

/// A character as the walker moves it.
#[derive(Clone, Debug)]
pub struct Rig {
    rot: Quat,
    scale: f32,
    hips: usize,
    /// World rotation of the hips' parent at rest, and the inverse of its rest model transform.
    hips_parent_world: Quat,
    hips_parent_model_inv: Mat4,
    left_ankle: usize,
    /// The rest facing in the hips' own frame.
    hips_forward: Vec3,
    /// Facing at rest (yaw, radians; 0 is +Z).
    rest_heading: f32,
    leg_length: f32,
    identity: Retargeter,
}

fn yaw(theta: f32) -> Quat {
    Quat::from_rotation_y(theta)
}

fn heading_of(v: Vec3) -> f32 {
    v.x.atan2(v.z)
}

fn wrap(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(t) - std::f32::consts::PI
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
    fn hips_world(&self, skeleton: &Skeleton, pose: &[Transform], s: &mut Fk) -> (Vec3, Quat) {
        world_fk(skeleton, pose, self.rot, self.scale, &mut s.rot, &mut s.pos, &mut s.scl);
        (s.pos[self.hips], s.rot[self.hips])
    }

    /// Writes a world hips position and rotation into a pose.
    fn set_hips(&self, pose: &mut [Transform], pos: Vec3, rot: Quat) {
        if let Some(h) = pose.get_mut(self.hips) {
            h.rotation = (self.hips_parent_world.inverse() * rot).normalize();
            h.translation = self.hips_parent_model_inv.transform_point3(self.rot.inverse() * pos / self.scale);
        }
    }
}

struct Fk {
    rot: Vec<Quat>,
    pos: Vec<Vec3>,
    scl: Vec<f32>,
}

impl Fk {
    fn new(n: usize) -> Self {
        Self { rot: vec![Quat::IDENTITY; n], pos: vec![Vec3::ZERO; n], scl: vec![1.0; n] }
    }
}

/// One walking clip cut to a step cycle.
#[derive(Clone, Debug)]
pub struct Gait {
    /// Clip name.
    pub name: String,
    /// Hips travel over one cycle, metres.
    pub stride: f32,
    /// Cycle duration, seconds.
    pub period: f32,
    /// Stride over period, m/s.
    pub speed: f32,
    /// The clip's own foot slide (leg lengths per second), as [`metrics`] measures it.
    pub foot_slide: f32,
    /// Local poses over the cycle, first touch-down to the next (both included).
    poses: Vec<Vec<Transform>>,
    /// Hips position relative to the cycle's straight path, in its heading frame (y: world
    /// height), and hips rotation relative to the heading.
    offsets: Vec<Vec3>,
    hips_rot: Vec<Quat>,
    /// Turn rate, radians per second (positive: to the left, about +Y).
    pub turn_rate: f32,
    /// The character's leg length (metres), which sizes its walks.
    leg_length: f32,
    /// Share of the cycle the left heel is down: over half for a walk (both feet down at
    /// times), under half for a jog or run (both feet up at times).
    duty: f32,
}

impl Gait {
    /// Cuts a walking clip on the rig's skeleton to one step cycle.
    ///
    /// # Errors
    /// The clip has no full cycle, does not walk forward, or its cycle does not repeat.
    pub fn new(
        rig: &Rig,
        skeleton: &Skeleton,
        map: &JointMap,
        name: &str,
        clip: &Clip,
    ) -> Result<Self, LocomotionError> {
        let frames = clip.frame_count();
        let dt = clip.frame_period();
        let mut fk = Fk::new(skeleton.len());
        let mut all = Vec::with_capacity(frames);
        let (mut hips, mut ankle) = (Vec::with_capacity(frames), Vec::with_capacity(frames));
        for f in 0..frames {
            let mut pose = skeleton.rest_local().to_vec();
            clip.sample(skeleton, clip.frame_time(f), &mut pose);
            let hw = rig.hips_world(skeleton, &pose, &mut fk);
            hips.push(hw);
            ankle.push(fk.pos[rig.left_ankle]);
            all.push(pose);
        }
        let contact = footplant::detect_contacts(&ankle, rig.leg_length, dt);
        // Touch-downs; a clip that starts in contact and ends out of it starts with one.
        let downs: Vec<usize> =
            (0..frames).filter(|&f| contact[f] && !contact[if f == 0 { frames - 1 } else { f - 1 }]).collect();
        // The cycle's length: the lag at which the left ankle, seen from the hips, repeats best
        // (the shortest one nearly as good as the best, not a multiple of it); contact flags
        // alone flicker where the heel peels off.
        // (In the hips' heading frame, so a turning clip repeats too.)
        let facing_at = |f: usize| heading_of(hips[f].1 * rig.hips_forward);
        let rel: Vec<Vec3> = (0..frames).map(|f| yaw(-facing_at(f)) * (ankle[f] - hips[f].0)).collect();
        let min_lag = ((0.3 / dt) as usize).max(4);
        let errs: Vec<(usize, f32)> = (min_lag..frames.saturating_sub(min_lag / 2))
            .map(|lag| {
                let n = frames - lag;
                (lag, (0..n).map(|f| rel[f + lag].distance_squared(rel[f])).sum::<f32>() / n as f32)
            })
            .collect();
        let best = errs.iter().map(|e| e.1).fold(f32::INFINITY, f32::min);
        let scale = rig.leg_length * rig.leg_length;
        let lag = errs
            .iter()
            .enumerate()
            .find(|&(i, &(_, e))| {
                let local_min =
                    errs.get(i.wrapping_sub(1)).is_none_or(|p| p.1 >= e) && errs.get(i + 1).is_none_or(|n| n.1 >= e);
                local_min && e <= best * 1.5 + 1e-4 * scale
            })
            .map(|(_, &(lag, _))| lag);
        let (a, b) = match (lag, downs.iter().find(|&&d| lag.is_some_and(|l| d + l < frames))) {
            (Some(l), Some(&a)) => (a, a + l),
            _ => return Err(LocomotionError::NoCycle(name.to_string())),
        };
        let travel = Vec3::new(hips[b].0.x - hips[a].0.x, 0.0, hips[b].0.z - hips[a].0.z);
        // A turning clip's hips follow an arc: `turn` over the cycle, the chord's heading
        // halfway between the headings at its ends, the arc a little longer than the chord.
        let turn = wrap(facing_at(b) - facing_at(a));
        let stride =
            if turn.abs() > 1e-4 { travel.length() * (turn / 2.0) / (turn / 2.0).sin() } else { travel.length() };
        let heading = heading_of(travel);
        let start_heading = heading - turn / 2.0;
        // Facing over the cycle: the hips' forward, on average.
        let facing = (a..b).map(|f| hips[f].1 * rig.hips_forward).sum::<Vec3>();
        if stride < 0.05 * rig.leg_length || wrap(heading_of(facing) - heading).abs() > 35f32.to_radians() {
            return Err(LocomotionError::NotForward(name.to_string()));
        }
        // Repeats: the pose at the second touch-down is the first's, moved by the stride.
        let same_height = (hips[b].0.y - hips[a].0.y).abs() < 0.05 * rig.leg_length;
        let turned = crate::math::quat_angle(yaw(turn) * hips[a].1, hips[b].1).to_degrees();
        let legs_alike = ["leftUpperLeg", "rightUpperLeg", "leftLowerLeg", "rightLowerLeg"].iter().all(|n| {
            bone(n)
                .and_then(|x| map.get(x))
                .is_none_or(|j| crate::math::quat_angle(all[a][j].rotation, all[b][j].rotation).to_degrees() < 25.0)
        });
        if !(same_height && turned < 12.0 && legs_alike && turn.abs() < MAX_CYCLE_TURN) {
            return Err(LocomotionError::NotPeriodic(name.to_string()));
        }
        let period = (b - a) as f32 * dt;
        let duty = contact[a..b].iter().filter(|&&c| c).count() as f32 / (b - a) as f32;
        let mut offsets = Vec::with_capacity(b - a + 1);
        let mut hips_rot = Vec::with_capacity(b - a + 1);
        for (i, f) in (a..=b).enumerate() {
            let phi = i as f32 / (b - a) as f32;
            // The point on the cycle's path (straight, or an arc of constant curvature) and
            // the path's heading there; offsets and rotations are taken in that frame.
            let h = start_heading + turn * phi;
            let along = if turn.abs() > 1e-4 {
                let (h0, k) = (start_heading, stride / turn);
                Vec3::new(k * (h0.cos() - h.cos()), 0.0, k * (h.sin() - h0.sin()))
            } else {
                travel * phi
            };
            let on_path = hips[a].0 + along;
            let unyaw = yaw(-h);
            let d = unyaw * Vec3::new(hips[f].0.x - on_path.x, 0.0, hips[f].0.z - on_path.z);
            offsets.push(Vec3::new(d.x, hips[f].0.y, d.z));
            hips_rot.push((unyaw * hips[f].1).normalize());
        }
        let m = metrics::evaluate(&rig.identity, skeleton, clip, map, skeleton, &all, map);
        // A seamless cycle: what the last frame misses of the first is spread evenly over the
        // cycle, so the phase wraps without a pop.
        let mut poses = all[a..=b].to_vec();
        let last = poses.len() - 1;
        let (first, end) = (poses[0].clone(), poses[last].clone());
        let (o0, r0) = (offsets[0], hips_rot[0]);
        let (on, rn) = (offsets[last], hips_rot[last]);
        for (i, pose) in poses.iter_mut().enumerate() {
            let phi = i as f32 / last as f32;
            for ((t, f0), fe) in pose.iter_mut().zip(&first).zip(&end) {
                let seam = crate::math::same_hemisphere(Quat::IDENTITY, fe.rotation.inverse() * f0.rotation);
                t.rotation = (t.rotation * Quat::IDENTITY.slerp(seam, phi)).normalize();
                t.translation += (f0.translation - fe.translation) * phi;
            }
            let seam = crate::math::same_hemisphere(Quat::IDENTITY, rn.inverse() * r0);
            hips_rot[i] = (hips_rot[i] * Quat::IDENTITY.slerp(seam, phi)).normalize();
            offsets[i] += (o0 - on) * phi;
        }
        Ok(Self {
            name: name.to_string(),
            stride,
            period,
            speed: stride / period,
            foot_slide: m.foot_slide,
            poses,
            offsets,
            hips_rot,
            leg_length: rig.leg_length,
            duty,
            turn_rate: turn / period,
        })
    }

    /// Pose, hips offset and hips rotation at phase `phi` (0..1).
    fn sample(&self, phi: f32, out: &mut [Transform]) -> (Vec3, Quat) {
        let n = self.poses.len() - 1;
        let x = phi.rem_euclid(1.0) * n as f32;
        let i = (x as usize).min(n - 1);
        let u = x - i as f32;
        for ((o, p), q) in out.iter_mut().zip(&self.poses[i]).zip(&self.poses[i + 1]) {
            o.rotation = p.rotation.slerp(q.rotation, u);
            o.translation = p.translation.lerp(q.translation, u);
            o.scale = p.scale.lerp(q.scale, u);
        }
        (self.offsets[i].lerp(self.offsets[i + 1], u), self.hips_rot[i].slerp(self.hips_rot[i + 1], u))
    }
}

/// Where and how to walk.
#[derive(Clone, Debug, PartialEq)]
pub struct Walk {
    /// World points (metres, the floor's height ignored) to pass, the last one to stop on.
    pub waypoints: Vec<Vec3>,
    /// Requested speed, m/s (clamped to the fastest clip).
    pub speed: f32,
    /// Frames per second of the result.
    pub fps: f32,
}

/// A walk performed.
#[derive(Clone, Debug)]
pub struct WalkResult {
    /// Local poses, one per frame, feet planted.
    pub poses: Vec<Vec<Transform>>,
    /// Where the hips came to rest (world, on the floor plane).
    pub end: Vec3,
    /// Final facing (yaw, radians from +Z).
    pub end_heading: f32,
    /// Horizontal distance from `end` to the last waypoint, metres.
    pub stop_error: f32,
    /// Foot slide of the walk, leg lengths per second.
    pub foot_slide: f32,
    /// Mean foot slide of the clips it blended, measured the same way.
    pub clips_foot_slide: f32,
    /// Names of the clips it blended.
    pub blended: Vec<String>,
    /// Frames at which each waypoint was reached (passed within 35 cm, or stopped on).
    pub reached: Vec<usize>,
}

/// Turn rate of the walker, radians per second.
const TURN_RATE: f32 = 2.0;
/// Sharpest turn, radians per metre walked.
const CURVATURE: f32 = 1.2;
/// Acceleration and braking, m/s².
const ACCELERATION: f32 = 1.2;
const BRAKING: f32 = 0.9;
/// Longest walk, seconds.
const MAX_SECONDS: f32 = 120.0;
/// The fastest stepping while slowing toward standing, relative to the slowest clip's cadence.
const MAX_CADENCE: f32 = 1.5;
/// A gait whose heel is down for more than this share of the cycle walks (the heel is down for
/// about half of a walk's cycle or more, the peel at its end not counted; for a third or less
/// of a jog's).
const WALK_DUTY: f32 = 0.4;
/// Width of the band of blend weights over which the walker changes between a walk and a jog.
const GAIT_CHANGE: f32 = 0.3;
/// An adult's leg (hip to ankle, metres): the size the walker's distances and accelerations
/// are set for.
const REFERENCE_LEG: f32 = 0.85;
/// The most a step cycle may turn (radians): more is a turn on the spot, not a walk.
const MAX_CYCLE_TURN: f32 = 1.6;
/// Below this turn rate (radians per second) a clip walks straight.
const STRAIGHT: f32 = 0.15;
/// Most foot-plant passes over a walk.
const PLANT_PASSES: usize = 3;
/// Blend weights toward standing at which the slowest clip's remaining stride is measured.
const STAND_LEVELS: usize = 8;

/// The speed profile and path of a walk, without poses: hips ground positions, headings and
/// speeds per frame. Ends standing on the last waypoint (or at `MAX_SECONDS`).
fn plan(start: Vec3, heading: f32, walk: &Walk, top: f32, size: f32) -> (Vec<(Vec3, f32, f32)>, Vec<usize>) {
    let dt = 1.0 / walk.fps;
    // Distances, speeds and accelerations below are an adult's; `size` scales them to the
    // character (a doll or a giant walks the same way at its own scale).
    let (accel, braking, curvature) = (ACCELERATION * size, BRAKING * size, CURVATURE / size);
    let (mut p, mut theta, mut u) = (Vec3::new(start.x, 0.0, start.z), heading, 0.0f32);
    let mut k = 0;
    let mut out = vec![(p, theta, 0.0)];
    let mut reached = Vec::new();
    let mut still = 0;
    let max_frames = (MAX_SECONDS * walk.fps) as usize;
    while out.len() < max_frames && k < walk.waypoints.len() {
        let target = Vec3::new(walk.waypoints[k].x, 0.0, walk.waypoints[k].z);
        let last = k + 1 == walk.waypoints.len();
        let to = target - p;
        let d = to.length();
        if !last && d < 0.35 * size {
            reached.push(out.len() - 1);
            k += 1;
            continue;
        }
        let err = if d > 1e-4 * size { wrap(heading_of(to) - theta) } else { 0.0 };
        // Turns follow the steps: a bounded rate, and a bounded curvature (so a planted foot
        // never has to twist far under a slow step); on the spot only when stuck close by.
        let by_distance = curvature * u * dt;
        let near = 0.05 * size;
        let max_turn = if u < 0.05 * size && d > near { TURN_RATE * dt * 0.5 } else { by_distance.min(TURN_RATE * dt) };
        if d > near || !last {
            theta = wrap(theta + err.clamp(-max_turn, max_turn));
        }
        // Slower while turning, but walking on (an arc, not a turn on the spot) unless the
        // point is close.
        let along = err.cos().max(0.0);
        let mut want = top * if last && d < 0.5 * size { along } else { along.max(0.35) };
        if last {
            want = want.min((2.0 * braking * d).sqrt());
        }
        u = if want > u { (u + accel * dt).min(want) } else { want.max(u - 3.0 * braking * dt) };
        let step = if last { (u * dt).min(d) } else { u * dt };
        p += yaw(theta) * Vec3::Z * step;
        out.push((p, theta, u));
        if last && d < 0.005 * size {
            still += 1;
            if still as f32 > 0.6 * walk.fps {
                reached.push(out.len() - 1);
                break;
            }
        }
    }
    (out, reached)
}

/// Walks the character from where it stands in `standing` along `walk`'s waypoints, blending
/// `gaits` by speed, and stops on the last waypoint, standing.
///
/// # Errors
/// `gaits` is empty.
pub fn walk(
    rig: &Rig,
    skeleton: &Skeleton,
    map: &JointMap,
    gaits: &[Gait],
    standing: &[Transform],
    walk: &Walk,
) -> Result<WalkResult, LocomotionError> {
    // Straight clips blend by speed; turning ones join in by turn rate.
    let (mut order, turning): (Vec<&Gait>, Vec<&Gait>) = gaits.iter().partition(|g| g.turn_rate.abs() < STRAIGHT);
    if order.is_empty() {
        return Err(LocomotionError::NoGaits);
    }
    order.sort_by(|a, b| a.speed.total_cmp(&b.speed));
    let top = top_speed(walk.speed, order[order.len() - 1].speed, rig.size());
    let mut fk = Fk::new(skeleton.len());
    let (stand_pos, stand_rot) = rig.hips_world(skeleton, standing, &mut fk);
    let stand_heading = heading_of(stand_rot * rig.hips_forward);
    let stand_offset = Vec3::new(0.0, stand_pos.y, 0.0);
    let stand_rel = (yaw(-stand_heading) * stand_rot).normalize();
    let size = rig.size();
    let (path, reached) = plan(stand_pos, stand_heading, walk, top, size);
    let slowest = order[0].speed;
    let mut blended = vec![false; order.len()];
    let (mut a, mut b) = (skeleton.rest_local().to_vec(), skeleton.rest_local().to_vec());
    // Blending the slowest clip toward standing shortens its steps: per blend weight
    // `m / STAND_LEVELS`, the share of the clip's stride that is left, measured as the reach of
    // the left ankle's fore-and-aft swing about the hips' path over the cycle.
    let stride_left: Vec<f32> = {
        let g = order[0];
        let n = g.poses.len();
        let reach = |s: f32, a: &mut Vec<Transform>, fk: &mut Fk| {
            let (mut lo, mut hi) = (f32::MAX, f32::MIN);
            for i in 0..n {
                let (off, rel) = g.sample(i as f32 / (n - 1) as f32, a);
                for (x, y) in a.iter_mut().zip(standing) {
                    x.rotation = x.rotation.slerp(y.rotation, s);
                }
                let (off, rel) = (off.lerp(stand_offset, s), rel.slerp(stand_rel, s));
                rig.set_hips(a, off, rel);
                rig.hips_world(skeleton, a, fk);
                let z = fk.pos[rig.left_ankle].z;
                (lo, hi) = (lo.min(z), hi.max(z));
            }
            hi - lo
        };
        let full = reach(0.0, &mut a, &mut fk).max(1e-6);
        (0..=STAND_LEVELS)
            .map(|m| (reach(m as f32 / STAND_LEVELS as f32, &mut a, &mut fk) / full).clamp(0.0, 1.0))
            .collect()
    };
    let left_at = |s: f32| {
        let x = s.clamp(0.0, 1.0) * STAND_LEVELS as f32;
        let m = (x as usize).min(STAND_LEVELS - 1);
        stride_left[m] + (stride_left[m + 1] - stride_left[m]) * (x - m as f32)
    };
    let mut phi = 0.0f32;
    let dt = 1.0 / walk.fps;
    let mut poses = Vec::with_capacity(path.len());
    // The walker's turn rate per frame, smoothed over a quarter second either side so a turning
    // clip fades in and out rather than popping in when a turn starts.
    let raw_rate: Vec<f32> =
        (0..path.len()).map(|f| if f == 0 { 0.0 } else { wrap(path[f].1 - path[f - 1].1) / dt }).collect();
    let half = (0.25 * walk.fps) as usize;
    let rate: Vec<f32> = (0..path.len())
        .map(|f| {
            let w = &raw_rate[f.saturating_sub(half)..(f + half + 1).min(path.len())];
            w.iter().sum::<f32>() / w.len() as f32
        })
        .collect();
    let mut turned = vec![false; turning.len()];
    let mut c = skeleton.rest_local().to_vec();
    for (f, &(p, theta, u)) in path.iter().enumerate() {
        let step = if f == 0 { 0.0 } else { p.distance(path[f - 1].0) };
        // The two clips around the speed and their weight; below the slowest, the slowest.
        let (i, j, w) = match order.iter().position(|g| g.speed >= u) {
            Some(0) => (0, 0, 0.0),
            None => (order.len() - 1, order.len() - 1, 0.0),
            Some(j) => {
                let (lo, hi) = (order[j - 1], order[j]);
                // The weight whose blended stride over blended period is the speed.
                let (mut w0, mut w1) = (0.0f32, 1.0f32);
                for _ in 0..20 {
                    let w = 0.5 * (w0 + w1);
                    let s = (lo.stride + (hi.stride - lo.stride) * w) / (lo.period + (hi.period - lo.period) * w);
                    if s < u {
                        w0 = w;
                    } else {
                        w1 = w;
                    }
                }
                let w = 0.5 * (w0 + w1);
                // A walk and a jog do not blend: one has both feet down at times, the other
                // both up, and a blend of their stances lets the planted foot drift. Between
                // them the walker changes gait over a short band of speeds (each clip played
                // at its own stride, its cadence following the speed), as people do.
                let walking = |g: &Gait| g.duty > WALK_DUTY;
                let w =
                    if walking(lo) == walking(hi) { w } else { crate::math::smoothstep((w - 0.5) / GAIT_CHANGE + 0.5) };
                (j - 1, j, w)
            }
        };
        // The turning clip that turns the same way at about this speed, weighted by the share
        // of its turn rate the walker turns at (and by how near its speed is).
        let omega = rate[f];
        let turn = turning
            .iter()
            .enumerate()
            .filter(|(_, g)| g.turn_rate * omega > 0.0)
            .map(|(k, g)| {
                let near = (1.0 - (u - g.speed).abs() / (0.5 * g.speed)).clamp(0.0, 1.0);
                (k, (omega / g.turn_rate).min(1.0) * near)
            })
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .filter(|&(_, t)| t > 0.0);
        let mut stride = order[i].stride + (order[j].stride - order[i].stride) * w;
        let mut cycle = order[i].period + (order[j].period - order[i].period) * w;
        if let Some((k, t)) = turn {
            stride += (turning[k].stride - stride) * t;
            cycle += (turning[k].period - cycle) * t;
        }
        // Slower than the slowest clip the pose blends toward standing, which shortens the
        // steps.
        let s = 1.0 - crate::math::smoothstep(u / (0.6 * slowest));
        // The time warp: the phase advances by distance over the (shortened) stride, so stance
        // feet stay put; the steps quicken as they shorten, up to half again the clip's cadence.
        let advance = step / (stride * if s > 0.0 { left_at(s) } else { 1.0 }).max(1e-4);
        phi = (phi + advance.min(MAX_CADENCE * dt / cycle)).rem_euclid(1.0);
        let (oa, ra) = order[i].sample(phi, &mut a);
        let (ob, rb) = order[j].sample(phi, &mut b);
        let mut pose = a.clone();
        for (x, y) in pose.iter_mut().zip(&b) {
            x.rotation = x.rotation.slerp(y.rotation, w);
        }
        let (mut off, mut rel) = (oa.lerp(ob, w), ra.slerp(rb, w));
        if let Some((k, t)) = turn {
            let (oc, rc) = turning[k].sample(phi, &mut c);
            for (x, y) in pose.iter_mut().zip(&c) {
                x.rotation = x.rotation.slerp(y.rotation, t);
            }
            off = off.lerp(oc, t);
            rel = rel.slerp(rc, t);
            turned[k] |= s < 1.0;
        }
        // Slower than the slowest clip: toward the standing pose.
        if s > 0.0 {
            for (x, y) in pose.iter_mut().zip(standing) {
                x.rotation = x.rotation.slerp(y.rotation, s);
            }
            off = off.lerp(stand_offset, s);
            rel = rel.slerp(stand_rel, s);
        }
        if s < 1.0 {
            blended[i] = true;
            blended[j] |= w > 0.0;
        }
        let ground = yaw(theta) * Vec3::new(off.x, 0.0, off.z);
        rig.set_hips(&mut pose, Vec3::new(p.x + ground.x, off.y, p.z + ground.z), yaw(theta) * rel);
        poses.push(pose);
    }
    let period = 1.0 / walk.fps;
    // Feet planted: contacts found on the walk itself, pinned by the retargeter's IK. Pinning
    // slows the feet around their plants, so the result can show a frame or two more of
    // contact than the blend did (a slow step's lift-off); each further pass pins what the
    // previous result shows, and the pass whose feet slide least is kept.
    let mut foot_slide = f32::INFINITY;
    let mut best = poses.clone();
    for _ in 0..PLANT_PASSES {
        let Ok(clip) = retarget::poses_to_clip("walk", period, skeleton, &poses) else { break };
        footplant::enforce(&rig.identity, skeleton, &clip, skeleton, map, map, &mut poses);
        let Ok(planted) = retarget::poses_to_clip("walk", period, skeleton, &poses) else { break };
        let m = metrics::evaluate(&rig.identity, skeleton, &planted, map, skeleton, &poses, map);
        if m.foot_slide < foot_slide {
            foot_slide = m.foot_slide;
            best.clone_from(&poses);
        }
        if m.foot_slide <= 0.0 {
            break;
        }
    }
    let poses = best;
    let foot_slide = if foot_slide.is_finite() { foot_slide } else { 0.0 };
    let used: Vec<&Gait> =
        order.iter().zip(&blended).chain(turning.iter().zip(&turned)).filter(|(_, b)| **b).map(|(g, _)| *g).collect();
    let clips_foot_slide = used.iter().map(|g| g.foot_slide).sum::<f32>() / used.len().max(1) as f32;
    let end_heading = path.last().map_or(stand_heading, |&(_, t, _)| t);
    let (hp, _) = poses.last().map_or((stand_pos, Quat::IDENTITY), |q| rig.hips_world(skeleton, q, &mut fk));
    let goal = walk.waypoints.last().copied().unwrap_or(hp);
    Ok(WalkResult {
        poses,
        end: Vec3::new(hp.x, 0.0, hp.z),
        end_heading,
        stop_error: Vec3::new(hp.x - goal.x, 0.0, hp.z - goal.z).length(),
        foot_slide,
        clips_foot_slide,
        blended: used.iter().map(|g| g.name.clone()).collect(),
        reached,
    })
}

/// The requested speed within what the clips do: at most the fastest clip's, at least 0.1 m/s
/// at an adult's size, unless every clip is slower.
fn top_speed(requested: f32, fastest: f32, size: f32) -> f32 {
    requested.min(fastest).max((0.1 * size).min(fastest))
}

/// The duration (seconds) a walk from `start` (world hips position) facing `heading` would take.
#[must_use]
pub fn duration(gaits: &[Gait], start: Vec3, heading: f32, walk: &Walk) -> f32 {
    let top = gaits.iter().filter(|g| g.turn_rate.abs() < STRAIGHT).map(|g| g.speed).fold(0.0f32, f32::max);
    if top <= 0.0 {
        return 0.0;
    }
    let size = gaits.first().map_or(1.0, |g| g.leg_length / REFERENCE_LEG);
    let (path, _) = plan(start, heading, walk, top_speed(walk.speed, top, size), size);
    path.len().saturating_sub(1) as f32 / walk.fps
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // Test code: a failure is a test failure.

    use super::*;
    use crate::{
        behavior::synth::{self, Direction, Spec},
        canonical,
        mapping::auto_map,
    };

    fn canonical_rig() -> (Skeleton, JointMap, Rig) {
        let s = canonical::skeleton();
        let map = JointMap::from_report(&auto_map(&s));
        let frame = crate::io::Imported::from_motion(s.clone(), Vec::new()).frame;
        let rig = Rig::new(&s, &frame, &map).unwrap();
        (s, map, rig)
    }

    fn walk_clip(speed: f32, turn: f32, direction: Direction, start: bool) -> Clip {
        let spec = Spec::Locomotion { speed, turn_rate: turn, direction, cycles: 3, start, stop: false };
        synth::synthesize(&spec, 60.0).unwrap().to_clip("w").unwrap()
    }

    #[test]
    fn a_walk_is_cut_to_a_seamless_cycle_and_others_are_refused() {
        let (s, map, rig) = canonical_rig();
        let g = Gait::new(&rig, &s, &map, "walk", &walk_clip(1.3, 0.0, Direction::Forward, false)).unwrap();
        // The synthesised walk: 1.3 m/s (within 5 %), one stride per cycle.
        assert!((g.speed - 1.3).abs() < 0.065, "speed {}", g.speed);
        // The cycle wraps without a pop: phase 0 and phase 1 are the same pose.
        let (mut a, mut b) = (s.rest_local().to_vec(), s.rest_local().to_vec());
        let (oa, ra) = g.sample(0.0, &mut a);
        let (ob, rb) = g.sample(0.99999, &mut b);
        assert!(oa.distance(ob) < 1e-3 && crate::math::quat_angle(ra, rb) < 1e-3, "{oa} {ob}");
        for (x, y) in a.iter().zip(&b) {
            assert!(crate::math::quat_angle(x.rotation, y.rotation) < 1e-3);
        }
        // A turning clip is a cycle about an arc, turning at its rate.
        let t = Gait::new(&rig, &s, &map, "turn", &walk_clip(1.2, 45.0, Direction::Forward, false)).unwrap();
        assert!((t.turn_rate.to_degrees() - 45.0).abs() < 2.0, "turn rate {}°/s", t.turn_rate.to_degrees());
        assert!((t.speed - 1.2).abs() < 0.1, "speed {}", t.speed);
        assert!(g.turn_rate.abs().to_degrees() < 1.0, "a straight walk turns {}°/s", g.turn_rate.to_degrees());
        // Backward and starting clips are not walking cycles.
        for (clip, what) in [
            (walk_clip(0.9, 0.0, Direction::Backward, false), "backward"),
            (walk_clip(1.3, 0.0, Direction::Forward, true), "start"),
        ] {
            assert!(Gait::new(&rig, &s, &map, what, &clip).is_err(), "{what} accepted");
        }
    }

    #[test]
    fn a_tiny_character_walks_without_a_panic() {
        // The canonical skeleton read as if in half-centimetres: under a centimetre tall, its
        // clips walk at a few millimetres per second, slower than any speed asked for.
        let s = canonical::skeleton();
        let map = JointMap::from_report(&auto_map(&s));
        let mut frame = crate::io::Imported::from_motion(s.clone(), Vec::new()).frame;
        frame.metres_per_unit *= 0.005;
        let rig = Rig::new(&s, &frame, &map).unwrap();
        let g = Gait::new(&rig, &s, &map, "walk", &walk_clip(1.3, 0.0, Direction::Forward, false)).unwrap();
        assert!(g.speed < 0.01, "speed {}", g.speed);
        let target = Vec3::new(0.0, 0.0, 0.01);
        let r = walk(
            &rig,
            &s,
            &map,
            std::slice::from_ref(&g),
            s.rest_local(),
            &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 },
        )
        .unwrap();
        assert!(!r.poses.is_empty());
        assert!(duration(&[g], Vec3::ZERO, 0.0, &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 }) > 0.0);
    }

    #[test]
    fn the_walker_stops_on_the_point() {
        let (s, map, rig) = canonical_rig();
        let gaits: Vec<Gait> = [0.9, 1.3, 1.7]
            .iter()
            .map(|&v| Gait::new(&rig, &s, &map, "walk", &walk_clip(v, 0.0, Direction::Forward, false)).unwrap())
            .collect();
        let target = Vec3::new(1.0, 0.0, 3.0);
        let r = walk(&rig, &s, &map, &gaits, s.rest_local(), &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 })
            .unwrap();
        assert!(r.stop_error < 0.05, "stopped {} m away", r.stop_error);
        assert!(r.foot_slide < 0.02, "slide {}", r.foot_slide);
        let (end, _) = rig.placement(&s, r.poses.last().unwrap());
        assert!(end.distance(target) < 0.05, "{end}");
        // It takes about as long as the plan says.
        let (start, heading) = rig.placement(&s, s.rest_local());
        let d = duration(&gaits, start, heading, &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 });
        assert!((d - (r.poses.len() - 1) as f32 / 30.0).abs() < 0.05, "{d}");
    }

    #[test]
    fn turning_blends_the_turning_clip_of_that_side() {
        let (s, map, rig) = canonical_rig();
        let mut gaits: Vec<Gait> = [0.9, 1.3]
            .iter()
            .map(|&v| Gait::new(&rig, &s, &map, "walk", &walk_clip(v, 0.0, Direction::Forward, false)).unwrap())
            .collect();
        for (name, rate) in [("left", 45.0), ("right", -45.0)] {
            gaits.push(Gait::new(&rig, &s, &map, name, &walk_clip(1.2, rate, Direction::Forward, false)).unwrap());
        }
        // Facing +Z; a point ahead and well to the right (-X): a right turn on the way.
        let target = Vec3::new(-3.0, 0.0, 2.0);
        let r = walk(&rig, &s, &map, &gaits, s.rest_local(), &Walk { waypoints: vec![target], speed: 1.2, fps: 30.0 })
            .unwrap();
        assert!(r.blended.iter().any(|n| n == "right"), "{:?}", r.blended);
        assert!(r.stop_error < 0.05, "stopped {} m away", r.stop_error);
        assert!(r.foot_slide <= 1.2 * r.clips_foot_slide + 1e-3, "slide {} vs {}", r.foot_slide, r.clips_foot_slide);
        // Straight ahead, no turning clip joins in.
        let ahead = Vec3::new(0.0, 0.0, 3.0);
        let r = walk(&rig, &s, &map, &gaits, s.rest_local(), &Walk { waypoints: vec![ahead], speed: 1.2, fps: 30.0 })
            .unwrap();
        assert!(r.blended.iter().all(|n| n == "walk"), "{:?}", r.blended);
    }
}
