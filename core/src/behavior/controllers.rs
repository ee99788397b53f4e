//! Behavior controllers applied on top of clip playback on a target character (paper §5.1):
//! gaze, head nods / shakes / tilts, and reaching with a grasp. Each is built once for a
//! character ([`Body`]) and then applied per frame to a local pose in place, without
//! allocation (the caller keeps a [`Scratch`]).
//!
//! Directions come from the character's own rest geometry: its left is the line from the right
//! thigh to the left one, up is world +Y, forward is left × up. So the controllers work on any
//! mapped humanoid, whatever its joint axes.

use glam::{Quat, Vec3};

use crate::{
    frame::CoordinateFrame,
    mapping::{JointMap, bone},
    math::Transform,
    retarget::{
        ik::{self, TwoBoneChain, TwoBoneIk},
        world_fk, world_from_model,
    },
    skeleton::Skeleton,
};

/// Why a character cannot take the controllers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// A bone the controllers need is not mapped.
    #[error("the {0} bone is not mapped")]
    Missing(&'static str),
}

/// One joint of the gaze chain: its share of the turn, speed and limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GazeJoint {
    /// Skeleton joint.
    pub joint: usize,
    /// Fraction of the remaining turn it takes (the last joint takes the rest).
    pub share: f32,
    /// Fastest turn, degrees per second.
    pub speed: f32,
    /// Largest turn away from the clip's pose, degrees.
    pub limit: f32,
}

/// Which joints take part in a gaze.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum GazeRange {
    /// The eyes alone (the head if the character has none).
    Eyes,
    /// Eyes and head.
    Head,
    /// Eyes, head and neck.
    Neck,
    /// Down to the chest.
    Chest,
    /// The whole upper body, down to the spine.
    Spine,
}

/// An arm: upper arm, forearm, hand, and the mapped finger joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// Upper arm, forearm and hand joints.
    pub chain: [usize; 3],
    /// Finger joints with their curl axis in the joint's own frame.
    pub fingers: Vec<(usize, Vec3)>,
}

/// A character prepared for the controllers.
#[derive(Clone, Debug)]
pub struct Body {
    rot: Quat,
    scale: f32,
    /// World directions at rest.
    pub left: Vec3,
    /// World up (+Y).
    pub up: Vec3,
    /// World forward (left × up).
    pub forward: Vec3,
    /// Spine to head, lowest first (only the mapped ones).
    chain: Vec<(usize, &'static str)>,
    head: usize,
    neck: Option<usize>,
    eyes: Vec<usize>,
    /// Forward in the head's and each eye's local frame.
    head_forward: Vec3,
    eye_forward: Vec<Vec3>,
    /// Left and right arms.
    pub arms: [Arm; 2],
    /// Rest world positions.
    pub rest_world: Vec<Vec3>,
}

/// Per-frame working memory of the controllers for one character.
#[derive(Clone, Debug)]
pub struct Scratch {
    rot: Vec<Quat>,
    pos: Vec<Vec3>,
    scl: Vec<f32>,
}

impl Body {
    /// Prepares a mapped character: needs hips, upper legs, head and both arms mapped.
    ///
    /// # Errors
    /// A required bone is not mapped.
    pub fn new(skeleton: &Skeleton, frame: &CoordinateFrame, map: &JointMap) -> Result<Self, ControllerError> {
        let get = |name: &'static str| bone(name).and_then(|b| map.get(b)).ok_or(ControllerError::Missing(name));
        let opt = |name: &'static str| bone(name).and_then(|b| map.get(b));
        let rot = world_from_model(frame);
        let scale = frame.metres_per_unit;
        let n = skeleton.len();
        let (mut wr, mut wp, mut ws) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
        world_fk(skeleton, skeleton.rest_local(), rot, scale, &mut wr, &mut wp, &mut ws);
        let (lt, rt) = (get("leftUpperLeg")?, get("rightUpperLeg")?);
        let up = Vec3::Y;
        let mut left = wp[lt] - wp[rt];
        left.y = 0.0;
        let left = left.normalize_or(Vec3::X);
        let forward = left.cross(up).normalize_or(Vec3::Z);
        let head = get("head")?;
        let chain: Vec<(usize, &'static str)> = ["spine", "chest", "upperChest", "neck", "head"]
            .into_iter()
            .filter_map(|b| opt(b).map(|j| (j, b)))
            .collect();
        let eyes: Vec<usize> = ["leftEye", "rightEye"].into_iter().filter_map(opt).collect();
        let eye_forward = eyes.iter().map(|&e| wr[e].inverse() * forward).collect();
        let arm = |side: &str| -> Result<Arm, ControllerError> {
            let names: [&'static str; 3] = if side == "left" {
                ["leftUpperArm", "leftLowerArm", "leftHand"]
            } else {
                ["rightUpperArm", "rightLowerArm", "rightHand"]
            };
            let chain = [get(names[0])?, get(names[1])?, get(names[2])?];
            let mut fingers = Vec::new();
            for (b, def) in crate::mapping::HUMANOID.iter().enumerate() {
                if def.group != crate::mapping::Group::Hand || !def.name.starts_with(side) {
                    continue;
                }
                let Some(j) = map.get(b) else { continue };
                // Curl: about the axis across the finger and up, so fingers bend toward the
                // palm of a hand held palm-down (T- and A-pose), thumbs included.
                let dir = skeleton.children(j).next().map_or(Vec3::ZERO, |c| wp[c] - wp[j]);
                let dir = if dir.length() > 1e-6 { dir } else { wp[j] - wp[chain[2]] };
                let axis = up.cross(dir).normalize_or_zero();
                if axis != Vec3::ZERO {
                    fingers.push((j, wr[j].inverse() * axis));
                }
            }
            Ok(Arm { chain, fingers })
        };
        Ok(Self {
            rot,
            scale,
            left,
            up,
            forward,
            head_forward: wr[head].inverse() * forward,
            chain,
            head,
            neck: opt("neck"),
            eyes,
            eye_forward,
            arms: [arm("left")?, arm("right")?],
            rest_world: wp,
        })
    }

    /// Working memory for one character.
    #[must_use]
    pub fn scratch(&self) -> Scratch {
        let n = self.rest_world.len();
        Scratch { rot: vec![Quat::IDENTITY; n], pos: vec![Vec3::ZERO; n], scl: vec![1.0; n] }
    }

    /// The gaze chain for `range`, lowest joint first, with shares, speeds and limits
    /// (eyes fastest, spine slowest).
    #[must_use]
    pub fn gaze_chain(&self, range: GazeRange) -> Vec<GazeJoint> {
        let from = match range {
            GazeRange::Eyes | GazeRange::Head => "head",
            GazeRange::Neck => "neck",
            GazeRange::Chest => "chest",
            GazeRange::Spine => "spine",
        };
        let order = ["spine", "chest", "upperChest", "neck", "head"];
        let start = order.iter().position(|b| *b == from).unwrap_or(4);
        self.chain
            .iter()
            .filter(|(_, b)| order.iter().position(|o| o == b).is_some_and(|i| i >= start))
            .filter(|(_, b)| range != GazeRange::Eyes || self.eyes.is_empty() || *b != "head")
            .map(|&(joint, b)| {
                let (share, speed, limit) = match b {
                    "spine" => (0.1, 25.0, 10.0),
                    "chest" => (0.12, 30.0, 10.0),
                    "upperChest" => (0.12, 35.0, 10.0),
                    "neck" => (0.35, 80.0, 40.0),
                    _ => (1.0, 140.0, 70.0),
                };
                GazeJoint { joint, share, speed, limit }
            })
            .collect()
    }

    /// World forward fk of `pose` into the scratch.
    fn fk(&self, skeleton: &Skeleton, pose: &[Transform], s: &mut Scratch) {
        world_fk(skeleton, pose, self.rot, self.scale, &mut s.rot, &mut s.pos, &mut s.scl);
    }

    /// Where the character looks in `pose` (world): the origin (between the eyes, else the
    /// head) and the direction (the eyes' mean, else the head's forward).
    pub fn gaze_ray(&self, skeleton: &Skeleton, pose: &[Transform], s: &mut Scratch) -> (Vec3, Vec3) {
        self.fk(skeleton, pose, s);
        self.gaze_ray_fk(s)
    }

    fn gaze_ray_fk(&self, s: &Scratch) -> (Vec3, Vec3) {
        if self.eyes.is_empty() {
            return (s.pos[self.head], (s.rot[self.head] * self.head_forward).normalize_or(self.forward));
        }
        let mut o = Vec3::ZERO;
        let mut d = Vec3::ZERO;
        for (k, &e) in self.eyes.iter().enumerate() {
            o += s.pos[e];
            d += s.rot[e] * self.eye_forward[k];
        }
        (o / self.eyes.len() as f32, d.normalize_or(self.forward))
    }

    /// Where the head points in `pose` (world origin between the eyes or at the head, and the
    /// head's forward): the body part of a gaze, which lags the eyes.
    pub fn head_ray(&self, skeleton: &Skeleton, pose: &[Transform], s: &mut Scratch) -> (Vec3, Vec3) {
        self.fk(skeleton, pose, s);
        self.head_ray_fk(s)
    }

    /// The head's direction and position (the origin the head chain turns about).
    fn head_ray_fk(&self, s: &Scratch) -> (Vec3, Vec3) {
        let o = if self.eyes.is_empty() {
            s.pos[self.head]
        } else {
            self.eyes.iter().map(|&e| s.pos[e]).sum::<Vec3>() / self.eyes.len() as f32
        };
        (o, (s.rot[self.head] * self.head_forward).normalize_or(self.forward))
    }

    /// Rotates joint `j` by the world-space rotation `d` (its descendants follow).
    fn turn(&self, skeleton: &Skeleton, pose: &mut [Transform], s: &Scratch, j: usize, d: Quat) {
        let parent = skeleton.parent(j).map_or(self.rot, |p| s.rot[p]);
        pose[j].rotation = (parent.inverse() * d * s.rot[j]).normalize();
    }
}

/// 0 below 0, 1 above 1, eased in and out between (the envelope of head movements and reaches).
/// Longest gaze chain (spine, chest, upper chest, neck, head).
const MAX_CHAIN: usize = 8;

/// Limits a rotation to `max_deg` degrees.
fn clamp_angle(q: Quat, max_deg: f32) -> Quat {
    let q = if q.w < 0.0 { -q } else { q };
    let a = q.angle_between(Quat::IDENTITY);
    let max = max_deg.to_radians();
    if a <= max || a < 1e-9 { q } else { Quat::IDENTITY.slerp(q, max / a) }
}

/// Moves `from` toward `to` by at most `max_rad`.
fn rotate_towards(from: Quat, to: Quat, max_rad: f32) -> Quat {
    let a = from.angle_between(to);
    if a <= max_rad || a < 1e-9 { to } else { from.slerp(to, max_rad / a) }
}

/// A gaze in progress: the turn each chain joint has reached, eased toward the target at its
/// own speed, and small saccades of the eyes while the gaze holds.
#[derive(Clone, Debug)]
pub struct Gaze {
    chain: Vec<GazeJoint>,
    current: Vec<Quat>,
    ideal: Vec<Quat>,
    eyes: Vec<Quat>,
    /// Scales every joint's speed.
    pub speed: f32,
    /// Scales the body's share (the head makes up the rest).
    pub intensity: f32,
    /// Small eye movements while holding (degrees; 0 for none).
    pub saccade_deg: f32,
    saccade: Quat,
    next_saccade: f32,
    clock: f32,
    seed: u32,
}

impl Gaze {
    /// A gaze with the joints of `range`.
    #[must_use]
    pub fn new(body: &Body, range: GazeRange) -> Self {
        let chain = body.gaze_chain(range);
        let k = chain.len();
        Self {
            chain,
            current: vec![Quat::IDENTITY; k],
            ideal: vec![Quat::IDENTITY; k],
            eyes: vec![Quat::IDENTITY; body.eyes.len()],
            speed: 1.0,
            intensity: 1.0,
            saccade_deg: 0.0,
            saccade: Quat::IDENTITY,
            next_saccade: 0.6,
            clock: 0.0,
            seed: 0x9E37_79B9,
        }
    }

    /// Advances `dt` seconds toward looking at `target` (world) and applies the gaze to
    /// `pose` (the clip's pose at this frame) in place.
    pub fn apply(
        &mut self,
        body: &Body,
        skeleton: &Skeleton,
        target: Vec3,
        dt: f32,
        pose: &mut [Transform],
        s: &mut Scratch,
    ) {
        self.step(body, skeleton, Some(target), dt, pose, s);
    }

    /// Advances `dt` seconds letting go: every joint eases back to the clip's pose.
    pub fn release(&mut self, body: &Body, skeleton: &Skeleton, dt: f32, pose: &mut [Transform], s: &mut Scratch) {
        self.step(body, skeleton, None, dt, pose, s);
    }

    /// True once a released gaze is back on the clip's pose.
    #[must_use]
    pub fn settled_back(&self) -> bool {
        self.current.iter().chain(&self.eyes).all(|q| q.angle_between(Quat::IDENTITY) < 1e-3)
    }

    fn step(
        &mut self,
        body: &Body,
        skeleton: &Skeleton,
        target: Option<Vec3>,
        dt: f32,
        pose: &mut [Transform],
        s: &mut Scratch,
    ) {
        self.clock += dt;
        // The turn each joint would take from the clip's pose, lowest first, each taking its
        // share of what is left (worked out on the pose, then undone).
        let n = self.chain.len().min(MAX_CHAIN);
        let mut saved = [Quat::IDENTITY; MAX_CHAIN];
        for (k, g) in self.chain.iter().take(n).enumerate() {
            saved[k] = pose[g.joint].rotation;
        }
        body.fk(skeleton, pose, s);
        for k in 0..n {
            let Some(target) = target else {
                self.ideal[k] = Quat::IDENTITY;
                continue;
            };
            let (o, d) = body.head_ray_fk(s);
            let want = (target - o).normalize_or(d);
            let total = Quat::from_rotation_arc(d, want);
            let g = self.chain[k];
            let share = if k + 1 == n { 1.0 } else { (g.share * self.intensity).clamp(0.0, 1.0) };
            let q = clamp_angle(Quat::IDENTITY.slerp(total, share), g.limit);
            self.ideal[k] = q;
            body.turn(skeleton, pose, s, g.joint, q);
            body.fk(skeleton, pose, s);
        }
        for (k, g) in self.chain.iter().take(n).enumerate() {
            pose[g.joint].rotation = saved[k];
        }
        // Ease each joint toward its ideal turn, then apply them in order.
        body.fk(skeleton, pose, s);
        for k in 0..n {
            let g = self.chain[k];
            let max = (g.speed * self.speed * dt).to_radians();
            self.current[k] = rotate_towards(self.current[k], self.ideal[k], max);
            body.turn(skeleton, pose, s, g.joint, self.current[k]);
            body.fk(skeleton, pose, s);
        }
        // Eyes: straight at the target (within ±35°), fastest, with saccades while holding.
        if self.saccade_deg > 0.0 && self.clock >= self.next_saccade {
            self.seed = self.seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let a = (self.seed >> 8) as f32 / (1u32 << 24) as f32 * std::f32::consts::TAU;
            let axis = (body.up * a.sin() + body.left * a.cos()).normalize_or(body.up);
            self.saccade = Quat::from_axis_angle(axis, self.saccade_deg.to_radians());
            self.next_saccade = self.clock + 0.4 + ((self.seed >> 4) & 0xFF) as f32 / 255.0;
        }
        for (k, &e) in body.eyes.iter().enumerate() {
            let d = (s.rot[e] * body.eye_forward[k]).normalize_or(body.forward);
            let ideal = match target {
                Some(target) => {
                    let want = (target - s.pos[e]).normalize_or(d);
                    clamp_angle(self.saccade * Quat::from_rotation_arc(d, want), 35.0)
                }
                None => Quat::IDENTITY,
            };
            let max = (600.0 * self.speed * dt).to_radians();
            self.eyes[k] = rotate_towards(self.eyes[k], ideal, max);
            body.turn(skeleton, pose, s, e, self.eyes[k]);
        }
    }
}

/// The kind of head movement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadKind {
    /// Up and down (yes).
    Nod,
    /// Side to side (no).
    Shake,
    /// Ear toward shoulder.
    Tilt,
}

/// A head nod, shake or tilt: `repeats` swings of `amount` degrees over `duration` seconds,
/// eased in and out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadMotion {
    /// Nod, shake or tilt.
    pub kind: HeadKind,
    /// Peak angle, degrees.
    pub amount: f32,
    /// Swings.
    pub repeats: f32,
    /// Seconds.
    pub duration: f32,
}

impl HeadMotion {
    /// The angle (degrees) at `t` seconds from the start.
    #[must_use]
    pub fn angle(&self, t: f32) -> f32 {
        if !(0.0..=self.duration).contains(&t) || self.duration <= 0.0 {
            return 0.0;
        }
        let u = t / self.duration;
        let env = crate::math::smoothstep(u / 0.2).min(crate::math::smoothstep((1.0 - u) / 0.2));
        self.amount * env * (std::f32::consts::TAU * self.repeats * u).sin()
    }

    /// Applies the movement at `t` to `pose`: 70 % at the head, 30 % at the neck (all at the
    /// head without one).
    pub fn apply(&self, body: &Body, skeleton: &Skeleton, t: f32, pose: &mut [Transform], s: &mut Scratch) {
        let axis = match self.kind {
            HeadKind::Nod => body.left,
            HeadKind::Shake => body.up,
            HeadKind::Tilt => body.forward,
        };
        let a = self.angle(t).to_radians();
        let parts: [(Option<usize>, f32); 2] = match body.neck {
            Some(n) => [(Some(n), 0.3), (Some(body.head), 0.7)],
            None => [(None, 0.0), (Some(body.head), 1.0)],
        };
        for (j, f) in parts {
            let Some(j) = j else { continue };
            body.fk(skeleton, pose, s);
            body.turn(skeleton, pose, s, j, Quat::from_axis_angle(axis, a * f));
        }
    }
}

/// A reach: the hand of `arm` (0 left, 1 right) to `target` (world), blended in over
/// `blend_in` seconds, held for `hold`, blended out over `blend_out`; the fingers close into a
/// grasp while it holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reach {
    /// 0 left, 1 right.
    pub arm: usize,
    /// World point for the hand (wrist joint).
    pub target: Vec3,
    /// Seconds to reach.
    pub blend_in: f32,
    /// Seconds held.
    pub hold: f32,
    /// Seconds to return.
    pub blend_out: f32,
    /// Finger curl at full grasp, degrees (0: no grasp).
    pub grasp_deg: f32,
}

/// The outcome of one reach frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachFrame {
    /// Blend weight at this time (1 while holding).
    pub weight: f32,
    /// Distance from the hand to the target after the IK, metres.
    pub error: f32,
    /// The target was within the arm's reach.
    pub reachable: bool,
}

impl Reach {
    /// Total length in seconds.
    #[must_use]
    pub fn duration(&self) -> f32 {
        self.blend_in + self.hold + self.blend_out
    }

    /// Blend weight at `t`.
    #[must_use]
    pub fn weight(&self, t: f32) -> f32 {
        if t < 0.0 || t > self.duration() {
            0.0
        } else if t < self.blend_in {
            crate::math::smoothstep(t / self.blend_in.max(1e-6))
        } else if t <= self.blend_in + self.hold {
            1.0
        } else {
            crate::math::smoothstep((self.duration() - t) / self.blend_out.max(1e-6))
        }
    }

    /// Applies the reach at `t` to `pose`: the arm solved with the retargeter's pseudo-inverse
    /// IK (the clip's arm pose as the null-space reference, which keeps its elbow swivel),
    /// blended by the weight; the hand keeps its world orientation from the clip.
    pub fn apply(
        &self,
        body: &Body,
        skeleton: &Skeleton,
        t: f32,
        pose: &mut [Transform],
        s: &mut Scratch,
    ) -> ReachFrame {
        let w = self.weight(t);
        let arm = &body.arms[self.arm.min(1)];
        let [u, l, h] = arm.chain;
        body.fk(skeleton, pose, s);
        let reach_len = s.pos[u].distance(s.pos[l]) + s.pos[l].distance(s.pos[h]);
        let reachable = s.pos[u].distance(self.target) <= reach_len * 0.999;
        if w <= 0.0 {
            return ReachFrame { weight: 0.0, error: s.pos[h].distance(self.target), reachable };
        }
        // The chain as the IK sees it: shoulder, elbow, wrist, with whatever twist joints lie
        // between them folded into the offsets (they turn with their parent).
        let parent = skeleton.parent(u);
        let (pr, pp, ps) = match parent {
            Some(p) => (s.rot[p], s.pos[p], s.scl[p]),
            None => (body.rot, Vec3::ZERO, body.scale),
        };
        let su = s.scl[u].max(1e-9);
        let sl = s.scl[l].max(1e-9);
        let chain = TwoBoneChain {
            parent_rot: pr,
            parent_pos: pp,
            parent_scale: ps,
            translations: [
                pr.inverse() * (s.pos[u] - pp) / ps.max(1e-9),
                s.rot[u].inverse() * (s.pos[l] - s.pos[u]) / su,
                s.rot[l].inverse() * (s.pos[h] - s.pos[l]) / sl,
            ],
            scales: [su / ps.max(1e-9), sl / su],
        };
        let upper_local = (pr.inverse() * s.rot[u]).normalize();
        let elbow_rel = (s.rot[u].inverse() * s.rot[l]).normalize();
        // The elbow's parent relative to the upper arm (identity without twist joints between).
        let lp = skeleton.parent(l).unwrap_or(u);
        let between = (s.rot[u].inverse() * s.rot[lp]).normalize();
        let mut start = [upper_local, elbow_rel];
        // A straight arm (T-pose) cannot shorten by small turns: bend the elbow first, the way
        // arms bend to reach forward (forearm forward, elbow back), which also sets the swivel.
        let (ud, fd) = ((s.pos[l] - s.pos[u]).normalize_or_zero(), (s.pos[h] - s.pos[l]).normalize_or_zero());
        if ud.dot(fd) > 0.97 {
            let axis = ud.cross(body.forward).normalize_or(body.up);
            let bend = Quat::from_axis_angle(axis, 30f32.to_radians());
            start[1] = (s.rot[u].inverse() * bend * s.rot[l]).normalize();
        }
        let sol = ik::solve(&TwoBoneIk {
            chain,
            start,
            reference: start,
            goal: self.target,
            iterations: 40,
            tolerance: 1e-4,
        });
        let hand_world = s.rot[h];
        // Back to the joints' own local rotations (the upper arm's parent is the chain's).
        let upper_new = sol.rotations[0];
        let elbow_new = (between.inverse() * sol.rotations[1]).normalize();
        let clip = [pose[u].rotation, pose[l].rotation];
        pose[u].rotation = clip[0].slerp(upper_new, w).normalize();
        pose[l].rotation = clip[1].slerp(elbow_new, w).normalize();
        // The hand keeps its world orientation.
        body.fk(skeleton, pose, s);
        pose[h].rotation = (skeleton.parent(h).map_or(body.rot, |p| s.rot[p]).inverse() * hand_world).normalize();
        // Grasp while holding.
        let grip = if t >= self.blend_in { w } else { 0.0 };
        if self.grasp_deg > 0.0 && grip > 0.0 {
            for &(j, axis) in &arm.fingers {
                pose[j].rotation =
                    (pose[j].rotation * Quat::from_axis_angle(axis, (self.grasp_deg * grip).to_radians())).normalize();
            }
        }
        body.fk(skeleton, pose, s);
        ReachFrame { weight: w, error: s.pos[h].distance(self.target), reachable }
    }
}

/// The world positions of the shoulder (upper arm joint) and the arm's length, for placing
/// reach targets.
#[must_use]
pub fn arm_reach(body: &Body, arm: usize) -> (Vec3, f32) {
    let [u, l, h] = body.arms[arm.min(1)].chain;
    let p = &body.rest_world;
    (p[u], p[u].distance(p[l]) + p[l].distance(p[h]))
}

/// One measured behavior test.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct TestResult {
    /// What was tested (`gaze yaw 40 pitch 10`, `reach left high`).
    pub name: String,
    /// The measure.
    pub value: f32,
    /// Its unit (`deg`, `cm`).
    pub unit: &'static str,
    /// The bar it must meet (`< 2 deg`).
    pub bar: String,
    /// Whether it met it.
    pub pass: bool,
}

/// One test of the battery with the pose it was measured in and its target (world), for
/// pictures of it.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The measure.
    pub result: TestResult,
    /// The local pose at the measured moment.
    pub pose: Vec<Transform>,
    /// The gaze or reach target.
    pub target: Option<Vec3>,
    /// Where a gaze looks from (between the eyes, or the head) in `pose`.
    pub gaze_origin: Option<Vec3>,
}

/// The behavior battery on a character standing in `base` (local pose): gaze at a target that
/// sweeps across the view and then holds (the error after it settles), nods and shakes (the
/// amplitude reached), reaches at three heights with each hand (the hand's distance from the
/// target), and a reach out of range (it must be reported). 60 frames per second.
pub fn battery(body: &Body, skeleton: &Skeleton, base: &[Transform]) -> Vec<TestResult> {
    battery_trials(body, skeleton, base).into_iter().map(|t| t.result).collect()
}

/// [`battery`] with each test's pose and target.
pub fn battery_trials(body: &Body, skeleton: &Skeleton, base: &[Transform]) -> Vec<Trial> {
    let mut out: Vec<Trial> = Vec::new();
    let mut s = body.scratch();
    let mut pose = base.to_vec();
    let dt = 1.0 / 60.0;
    let (origin, _) = body.gaze_ray(skeleton, base, &mut s);
    let dir = |yaw: f32, pitch: f32| {
        Quat::from_axis_angle(body.left, -pitch.to_radians())
            * Quat::from_axis_angle(body.up, yaw.to_radians())
            * body.forward
    };
    // Gaze: a target 2 m away sweeping from 50° right to the end point over 2 s, then held 2 s.
    for (yaw, pitch) in [(-45.0f32, 0.0f32), (0.0, -15.0), (30.0, 10.0), (60.0, 0.0)] {
        let mut gaze = Gaze::new(body, GazeRange::Spine);
        gaze.saccade_deg = 0.3;
        for f in 0..240 {
            let u = (f as f32 / 120.0).min(1.0);
            let target = origin + dir(-50.0 + (yaw + 50.0) * u, pitch * u) * 2.0;
            pose.copy_from_slice(base);
            gaze.apply(body, skeleton, target, dt, &mut pose, &mut s);
        }
        let target = origin + dir(yaw, pitch) * 2.0;
        let (o, d) = body.gaze_ray(skeleton, &pose, &mut s);
        let err = d.angle_between(target - o).to_degrees();
        let result = TestResult {
            name: format!("gaze yaw {yaw:.0} pitch {pitch:.0}"),
            value: err,
            unit: "deg",
            bar: "< 2 deg".into(),
            pass: err < 2.0,
        };
        out.push(Trial { result, pose: pose.clone(), target: Some(target), gaze_origin: Some(o) });
    }
    // Nod and shake: the peak reached against the 15° asked for.
    for kind in [HeadKind::Nod, HeadKind::Shake] {
        let m = HeadMotion { kind, amount: 15.0, repeats: 2.0, duration: 2.0 };
        let (_, d0) = body.head_ray(skeleton, base, &mut s);
        let mut peak: f32 = 0.0;
        let mut at_peak = pose.clone();
        for f in 0..=120 {
            pose.copy_from_slice(base);
            m.apply(body, skeleton, f as f32 * dt, &mut pose, &mut s);
            let (_, d) = body.head_ray(skeleton, &pose, &mut s);
            let a = d.angle_between(d0).to_degrees();
            if a > peak {
                peak = a;
                at_peak.copy_from_slice(&pose);
            }
        }
        let name = if kind == HeadKind::Nod { "head nod 15 deg" } else { "head shake 15 deg" };
        let result = TestResult {
            name: name.into(),
            value: peak,
            unit: "deg",
            bar: "15 ± 1.5 deg".into(),
            pass: (peak - 15.0).abs() < 1.5,
        };
        out.push(Trial { result, pose: at_peak, target: None, gaze_origin: None });
    }
    // Reaches: in front of each shoulder at 80 % of the arm's length, low, level and high.
    for arm in 0..2 {
        let (shoulder, len) = arm_reach(body, arm);
        let side = if arm == 0 { body.left } else { -body.left };
        for (label, elevation) in [("low", -35.0f32), ("middle", 0.0), ("high", 35.0)] {
            let d = (Quat::from_axis_angle(body.left, -elevation.to_radians()) * body.forward + side * 0.3).normalize();
            let r = Reach {
                arm,
                target: shoulder + d * 0.8 * len,
                blend_in: 0.5,
                hold: 1.0,
                blend_out: 0.5,
                grasp_deg: 45.0,
            };
            pose.copy_from_slice(base);
            let f = r.apply(body, skeleton, 1.0, &mut pose, &mut s);
            let result = TestResult {
                name: format!("reach {} {label}", if arm == 0 { "left" } else { "right" }),
                value: f.error * 100.0,
                unit: "cm",
                bar: "< 1 cm".into(),
                pass: f.reachable && f.error < 0.01,
            };
            out.push(Trial { result, pose: pose.clone(), target: Some(r.target), gaze_origin: None });
        }
        let far = Reach {
            arm,
            target: shoulder + body.forward * 1.6 * len,
            blend_in: 0.5,
            hold: 1.0,
            blend_out: 0.5,
            grasp_deg: 0.0,
        };
        pose.copy_from_slice(base);
        let f = far.apply(body, skeleton, 1.0, &mut pose, &mut s);
        let result = TestResult {
            name: format!("reach {} out of range is reported", if arm == 0 { "left" } else { "right" }),
            value: f.error * 100.0,
            unit: "cm",
            bar: "reported unreachable".into(),
            pass: !f.reachable,
        };
        out.push(Trial { result, pose: pose.clone(), target: Some(far.target), gaze_origin: None });
    }
    out
}
