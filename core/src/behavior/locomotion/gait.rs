//! Walking clips cut to one step cycle ([`Gait`]): the cycle found from the left foot's
//! touch-downs and the lag at which its swing repeats, its stride, period, speed and turn rate
//! measured, the hips stored relative to the cycle's path (straight, or an arc), and the cycle
//! made seamless so its phase wraps without a pop.

use glam::{Quat, Vec3};

use super::{LocomotionError, heading_of, rig::Fk, rig::Rig, wrap, yaw};
use crate::{
    mapping::{JointMap, bone},
    math::Transform,
    metrics,
    motion::Clip,
    retarget::footplant,
    skeleton::Skeleton,
};

/// The most a step cycle may turn (radians): more is a turn on the spot, not a walk.
const MAX_CYCLE_TURN: f32 = 1.6;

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
    pub(super) poses: Vec<Vec<Transform>>,
    /// Hips position relative to the cycle's straight path, in its heading frame (y: world
    /// height), and hips rotation relative to the heading.
    pub(super) offsets: Vec<Vec3>,
    pub(super) hips_rot: Vec<Quat>,
    /// Turn rate, radians per second (positive: to the left, about +Y).
    pub turn_rate: f32,
    /// The character's leg length (metres), which sizes its walks.
    pub(super) leg_length: f32,
    /// Share of the cycle the left heel is down: over half for a walk (both feet down at
    /// times), under half for a jog or run (both feet up at times).
    pub(super) duty: f32,
}

/// A clip sampled frame by frame on the rig: local poses, world hips (position, rotation) and
/// world left ankle.
struct Sampled {
    all: Vec<Vec<Transform>>,
    hips: Vec<(Vec3, Quat)>,
    ankle: Vec<Vec3>,
}

/// How the hips travel over a cycle: a straight chord or an arc turning by `turn`.
struct Arc {
    /// Hips travel over the cycle on the floor (the chord).
    travel: Vec3,
    /// Turn over the cycle, radians.
    turn: f32,
    /// Length of the path (the arc, a little longer than the chord when turning).
    stride: f32,
    /// Heading of the path at the cycle's start.
    start_heading: f32,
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
        let Sampled { all, hips, ankle } = sample_clip(rig, skeleton, clip);
        let contact = footplant::detect_contacts(&ankle, rig.leg_length, dt);
        let downs = touch_downs(&contact);
        let lag = cycle_lag(rig, &hips, &ankle, dt);
        let (a, b) = match (lag, downs.iter().find(|&&d| lag.is_some_and(|l| d + l < frames))) {
            (Some(l), Some(&a)) => (a, a + l),
            _ => return Err(LocomotionError::NoCycle(name.to_string())),
        };
        let Some(arc) = forward_arc(rig, &hips, a, b) else {
            return Err(LocomotionError::NotForward(name.to_string()));
        };
        if !repeats(rig, map, &hips, &all, (a, b), arc.turn) {
            return Err(LocomotionError::NotPeriodic(name.to_string()));
        }
        let period = (b - a) as f32 * dt;
        let duty = contact[a..b].iter().filter(|&&c| c).count() as f32 / (b - a) as f32;
        let (mut offsets, mut hips_rot) = path_offsets(&hips, a, b, &arc);
        let m = metrics::evaluate(&rig.identity, skeleton, clip, map, skeleton, &all, map);
        let mut poses = all[a..=b].to_vec();
        make_seamless(&mut poses, &mut offsets, &mut hips_rot);
        Ok(Self {
            name: name.to_string(),
            stride: arc.stride,
            period,
            speed: arc.stride / period,
            foot_slide: m.foot_slide,
            poses,
            offsets,
            hips_rot,
            leg_length: rig.leg_length,
            duty,
            turn_rate: arc.turn / period,
        })
    }

    /// Pose, hips offset and hips rotation at phase `phi` (0..1).
    pub(super) fn sample(&self, phi: f32, out: &mut [Transform]) -> (Vec3, Quat) {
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

/// Every frame of the clip on the rig: its local pose, world hips and world left ankle.
fn sample_clip(rig: &Rig, skeleton: &Skeleton, clip: &Clip) -> Sampled {
    let frames = clip.frame_count();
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
    Sampled { all, hips, ankle }
}

/// Touch-downs of the left foot; a clip that starts in contact and ends out of it starts with
/// one.
fn touch_downs(contact: &[bool]) -> Vec<usize> {
    let frames = contact.len();
    (0..frames).filter(|&f| contact[f] && !contact[if f == 0 { frames - 1 } else { f - 1 }]).collect()
}

/// Facing of the hips at a frame (yaw, radians from +Z).
fn facing_at(rig: &Rig, hips: &[(Vec3, Quat)], f: usize) -> f32 {
    heading_of(hips[f].1 * rig.hips_forward)
}

/// The cycle's length in frames: the lag at which the left ankle, seen from the hips, repeats
/// best (the shortest one nearly as good as the best, not a multiple of it); contact flags
/// alone flicker where the heel peels off. (In the hips' heading frame, so a turning clip
/// repeats too.)
fn cycle_lag(rig: &Rig, hips: &[(Vec3, Quat)], ankle: &[Vec3], dt: f32) -> Option<usize> {
    let frames = hips.len();
    let rel: Vec<Vec3> = (0..frames).map(|f| yaw(-facing_at(rig, hips, f)) * (ankle[f] - hips[f].0)).collect();
    let min_lag = ((0.3 / dt) as usize).max(4);
    let errs: Vec<(usize, f32)> = (min_lag..frames.saturating_sub(min_lag / 2))
        .map(|lag| {
            let n = frames - lag;
            (lag, (0..n).map(|f| rel[f + lag].distance_squared(rel[f])).sum::<f32>() / n as f32)
        })
        .collect();
    let best = errs.iter().map(|e| e.1).fold(f32::INFINITY, f32::min);
    let scale = rig.leg_length * rig.leg_length;
    errs.iter()
        .enumerate()
        .find(|&(i, &(_, e))| {
            let local_min =
                errs.get(i.wrapping_sub(1)).is_none_or(|p| p.1 >= e) && errs.get(i + 1).is_none_or(|n| n.1 >= e);
            local_min && e <= best * 1.5 + 1e-4 * scale
        })
        .map(|(_, &(lag, _))| lag)
}

/// The path of the hips over the cycle `a..=b`, or `None` when the cycle does not travel where
/// the character faces (too short a stride, or travelling more than 35° off its facing).
fn forward_arc(rig: &Rig, hips: &[(Vec3, Quat)], a: usize, b: usize) -> Option<Arc> {
    let travel = Vec3::new(hips[b].0.x - hips[a].0.x, 0.0, hips[b].0.z - hips[a].0.z);
    // A turning clip's hips follow an arc: `turn` over the cycle, the chord's heading
    // halfway between the headings at its ends, the arc a little longer than the chord.
    let turn = wrap(facing_at(rig, hips, b) - facing_at(rig, hips, a));
    let stride = if turn.abs() > 1e-4 { travel.length() * (turn / 2.0) / (turn / 2.0).sin() } else { travel.length() };
    let heading = heading_of(travel);
    let start_heading = heading - turn / 2.0;
    // Facing over the cycle: the hips' forward, on average.
    let facing = (a..b).map(|f| hips[f].1 * rig.hips_forward).sum::<Vec3>();
    if stride < 0.05 * rig.leg_length || wrap(heading_of(facing) - heading).abs() > 35f32.to_radians() {
        return None;
    }
    Some(Arc { travel, turn, stride, start_heading })
}

/// Whether the cycle repeats: the pose at the second touch-down is the first's, moved by the
/// stride (same hips height, hips turned by the cycle's turn, legs alike), and the cycle turns
/// less than a turn on the spot.
fn repeats(
    rig: &Rig,
    map: &JointMap,
    hips: &[(Vec3, Quat)],
    all: &[Vec<Transform>],
    (a, b): (usize, usize),
    turn: f32,
) -> bool {
    let same_height = (hips[b].0.y - hips[a].0.y).abs() < 0.05 * rig.leg_length;
    let turned = crate::math::quat_angle(yaw(turn) * hips[a].1, hips[b].1).to_degrees();
    let legs_alike = ["leftUpperLeg", "rightUpperLeg", "leftLowerLeg", "rightLowerLeg"].iter().all(|n| {
        bone(n)
            .and_then(|x| map.get(x))
            .is_none_or(|j| crate::math::quat_angle(all[a][j].rotation, all[b][j].rotation).to_degrees() < 25.0)
    });
    same_height && turned < 12.0 && legs_alike && turn.abs() < MAX_CYCLE_TURN
}

/// Hips offsets from the cycle's path (in the path's heading frame, y the world height) and
/// hips rotations relative to that heading, for frames `a..=b`.
fn path_offsets(hips: &[(Vec3, Quat)], a: usize, b: usize, arc: &Arc) -> (Vec<Vec3>, Vec<Quat>) {
    let &Arc { travel, turn, stride, start_heading } = arc;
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
    (offsets, hips_rot)
}

/// A seamless cycle: what the last frame misses of the first is spread evenly over the cycle,
/// so the phase wraps without a pop.
fn make_seamless(poses: &mut [Vec<Transform>], offsets: &mut [Vec3], hips_rot: &mut [Quat]) {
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
}
