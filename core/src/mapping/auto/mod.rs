//! Automatic joint mapping (paper §3, Algorithms 1–3), topology and geometry first.
//!
//! ```text
//!  pose positions ──► mirror-symmetric child pairs (bone-length profiles, pose independent)
//!        │                 │
//!        │        legs: the pair that reaches the floor ──► hips = their parent (Alg. 1)
//!        │        arms: the pair nearest the hips in the upper body ──► chest (Alg. 2)
//!        │        head chain: the remaining chain that rises highest from the chest
//!        ▼
//!  chains scored as hypotheses (upper / elbow / wrist, thigh / knee / ankle) on bone ratios,
//!  lateral offsets, collinearity of skipped twist joints and name evidence (Alg. 3)
//!        ▼
//!  left / right from geometry (left = up × forward, forward from feet or knees), names as a
//!  tie-break; fingers ordered across the hand from the thumb (the chain set apart).
//! ```
//!
//! Every bone gets a confidence from the cost margin to its best alternative, the runner-up joint
//! and a one-line reason. Nothing aborts on one missing bone.
//!
//! # How it works
//!
//! [`auto_map_with`] builds a `Mapper` (this file: the skeleton's positions, children, height and
//! the name evidence of every joint) and runs its steps in this order; the first step that fails
//! marks the skeleton as not a humanoid and stops. A second, partial pass then runs the same
//! steps past a missing leg, arm or head (one leg reaching the floor, one arm off the midline)
//! and reports what it found, still not a humanoid, with the reason and what is missing.
//!
//! 1. The hips ([`torso`], Algorithm 1): the joint whose two mirror-symmetric children reach the
//!    floor (the legs); climbed past a pelvis helper to the joint that also carries the upper
//!    body, and moved up to a Biped pelvis.
//! 2. The chest and the arm roots ([`arms`], Algorithm 2): the mirror-symmetric pair of long
//!    chains nearest the hips in the upper body.
//! 3. The sagittal plane ([`sides`]): the lateral axis from the leg (else arm) roots.
//! 4. The head chain ([`torso`]): the chain from the chest that rises highest.
//! 5. The limb chains, side-agnostic ([`legs`] and [`arms`], Algorithm 3): every (upper, middle,
//!    end) triple along each chain scored as a hypothesis ([`scoring`]); mirror-symmetric limbs
//!    take the same positions along their chains.
//! 6. Left and right ([`sides`]): forward from the toes, the motion, the knee and elbow bend or
//!    the file's axes; names break ties.
//! 7. The bones are set: hips, neck and head, spine and chest ([`torso`]); legs and toes
//!    ([`legs`]); clavicles, arms and hands ([`arms`]); fingers ([`hands`]); eyes and jaw
//!    ([`face`]).
//!
//! The geometric measures every step uses (reach, heights, main paths, the symmetry of two
//! subtrees) live in [`geometry`].

mod arms;
mod face;
mod geometry;
mod hands;
mod legs;
mod scoring;
mod sides;
mod torso;

use glam::Vec3;

use super::{
    names::{self, NameInfo},
    profile::{Bone, HUMANOID, Side, bone},
};
use crate::skeleton::{JointIndex, Skeleton};
use geometry::up_of;

/// Geometry the mapper works on.
#[derive(Clone, Debug)]
pub struct MapInput<'a> {
    /// Model-space joint positions of a representative pose (rest pose, or a frame when the
    /// rest pose is not meaningful).
    pub positions: &'a [Vec3],
    /// Model-space end-site positions per joint, where the file has them.
    pub tips: &'a [Option<Vec3>],
    /// The character's up direction.
    pub up: Vec3,
    /// The direction the character faces, when known from the file's axes (weak evidence: used
    /// only when feet and knees are silent).
    pub forward: Option<Vec3>,
    /// The facing measured over the motion (knees bend forward, elbows backward): strong
    /// evidence, second only to the toes.
    pub motion_forward: Option<Vec3>,
}

/// The guess for one canonical bone.
#[derive(Clone, Debug, PartialEq)]
pub struct BoneGuess {
    /// The canonical bone.
    pub bone: Bone,
    /// The chosen joint, if any.
    pub joint: Option<JointIndex>,
    /// 0..=1; below [`AMBIGUOUS`] the artist should check it.
    pub confidence: f32,
    /// The best alternative joint.
    pub runner_up: Option<JointIndex>,
    /// Why, in one line.
    pub reason: String,
}

/// Confidence below which a guess is flagged ambiguous.
pub const AMBIGUOUS: f32 = 0.5;

/// Result of [`auto_map`].
#[derive(Clone, Debug, PartialEq)]
pub struct MappingReport {
    /// False when the skeleton is not a humanoid; `reason` says why.
    pub humanoid: bool,
    /// Why the skeleton is not a humanoid.
    pub reason: Option<String>,
    /// One guess per canonical bone, in profile order.
    pub bones: Vec<BoneGuess>,
    /// Non-fatal findings (names contradicting geometry, ...).
    pub warnings: Vec<String>,
}

impl MappingReport {
    /// The chosen joint of a bone.
    #[must_use]
    pub fn joint(&self, b: Bone) -> Option<JointIndex> {
        self.bones.get(b).and_then(|g| g.joint)
    }

    /// Mapped bones whose confidence is below [`AMBIGUOUS`].
    #[must_use]
    pub fn ambiguous(&self) -> Vec<Bone> {
        self.bones.iter().filter(|g| g.joint.is_some() && g.confidence < AMBIGUOUS).map(|g| g.bone).collect()
    }

    /// Required bones that were not found.
    #[must_use]
    pub fn missing_required(&self) -> Vec<Bone> {
        self.bones.iter().filter(|g| g.joint.is_none() && HUMANOID[g.bone].required).map(|g| g.bone).collect()
    }
}

/// Maps a skeleton using its rest pose, with up detected from the geometry.
#[must_use]
pub fn auto_map(skeleton: &Skeleton) -> MappingReport {
    let p = skeleton.rest_positions();
    let model = skeleton.rest_model();
    let tips: Vec<Option<Vec3>> =
        skeleton.end_sites().iter().enumerate().map(|(j, e)| e.map(|e| model[j].transform_point3(e))).collect();
    let frame = crate::frame::detect(&[&p], skeleton.parents());
    auto_map_with(
        skeleton,
        &MapInput { positions: &p, tips: &tips, up: frame.up.vector(), forward: None, motion_forward: None },
    )
}

/// Maps a skeleton in a given pose.
#[must_use]
pub fn auto_map_with(skeleton: &Skeleton, input: &MapInput<'_>) -> MappingReport {
    let mut m = Mapper::new(skeleton, input);
    m.run();
    if m.humanoid {
        return m.finish();
    }
    // A skeleton that does not stand along the given up may be a whole figure turned in its
    // file (an armature transform baked into the joints): try the up its own legs give.
    for up in m.body_ups() {
        let mut tilted = Mapper::new(skeleton, &MapInput { up, ..input.clone() });
        tilted.axes_trusted = false;
        tilted.run();
        if tilted.humanoid {
            let deg = up.angle_between(input.up.normalize_or(Vec3::Y)).to_degrees();
            tilted.warnings.push(format!(
                "the skeleton does not stand along the file's up axis; its legs stand {deg:.0}° from it, and that up is used"
            ));
            return tilted.finish();
        }
    }
    // Not a humanoid: a second pass gives the best partial map (the most bones, along the file's
    // up or one the legs or the neck give), flagged, with the reason.
    if m.partial_allowed() {
        let mut best: Option<(usize, Mapper<'_>)> = None;
        m.partial = true;
        for (k, up) in std::iter::once(input.up).chain(m.body_ups()).enumerate() {
            let mut partial = Mapper::new(skeleton, &MapInput { up, ..input.clone() });
            partial.partial = true;
            partial.axes_trusted = k == 0;
            partial.run();
            let found = partial.guesses.iter().filter(|g| g.joint.is_some()).count();
            if partial.partial && found > 0 && best.as_ref().is_none_or(|b| found > b.0) {
                best = Some((found, partial));
            }
        }
        if let Some((_, p)) = best {
            return p.finish();
        }
    }
    m.finish()
}

/// The mapper's state: the pose it reads and the guesses it writes. The steps are `impl` blocks
/// in the child modules, one per stage.
struct Mapper<'a> {
    /// The skeleton being mapped.
    s: &'a Skeleton,
    /// Model-space joint positions of the pose mapped.
    p: Vec<Vec3>,
    /// Model-space end-site positions per joint.
    tip: Vec<Option<Vec3>>,
    /// Unit up direction.
    up: Vec3,
    /// The file's forward axis, when known (weak evidence).
    forward_hint: Option<Vec3>,
    /// The facing measured over the motion, when known (strong evidence).
    motion_forward: Option<Vec3>,
    /// Height of the figure along `up` (joints and end sites), at least 1e-6.
    h: f32,
    /// Lowest point along `up`.
    floor: f32,
    /// Children of each joint.
    children: Vec<Vec<usize>>,
    /// One past the last joint of each joint's subtree (joints are in depth-first order).
    end: Vec<usize>,
    /// Name evidence per joint.
    names: Vec<NameInfo>,
    /// One guess per canonical bone, in profile order.
    guesses: Vec<BoneGuess>,
    /// Non-fatal findings.
    warnings: Vec<String>,
    /// False once a step has found the skeleton is not a humanoid.
    humanoid: bool,
    /// Why it is not a humanoid (the first reason found).
    reason: Option<String>,
    /// Whether the file's axes describe this figure (false once it is mapped along the up its
    /// own legs give, turned in its file).
    axes_trusted: bool,
    /// Sagittal-plane normal (points to one side) and a point on it.
    lateral: Vec3,
    midpoint: Vec3,
    /// A second pass after the humanoid test failed: a missing limb or head does not stop the
    /// steps, so the artist gets the best partial map (flagged not humanoid, with the reason).
    partial: bool,
    /// What a partial map found missing, for the reason.
    missing: Vec<String>,
}

impl<'a> Mapper<'a> {
    /// Reads the pose and the names; no guess yet.
    fn new(s: &'a Skeleton, input: &MapInput<'_>) -> Self {
        let n = s.len();
        let up = input.up.try_normalize().unwrap_or(Vec3::Y);
        let p: Vec<Vec3> = (0..n).map(|j| input.positions.get(j).copied().unwrap_or(Vec3::ZERO)).collect();
        let tip: Vec<Option<Vec3>> = (0..n).map(|j| input.tips.get(j).copied().flatten()).collect();
        let mut children = vec![Vec::new(); n];
        for j in 1..n {
            if let Some(par) = s.parent(j) {
                children[par].push(j);
            }
        }
        let mut end = vec![0usize; n];
        for j in (0..n).rev() {
            end[j] = end[j].max(j + 1);
            if let Some(par) = s.parent(j) {
                end[par] = end[par].max(end[j]);
            }
        }
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for (j, x) in p.iter().enumerate() {
            for q in std::iter::once(*x).chain(tip[j]) {
                lo = lo.min(up_of(q, up));
                hi = hi.max(up_of(q, up));
            }
        }
        let h = (hi - lo).max(1e-6);
        let prefix = names::shared_prefix(s.names());
        let names = s.names().iter().map(|nm| names::read(nm, &prefix)).collect();
        let guesses = (0..HUMANOID.len())
            .map(|b| BoneGuess { bone: b, joint: None, confidence: 0.0, runner_up: None, reason: "not found".into() })
            .collect();
        Self {
            s,
            p,
            tip,
            up,
            forward_hint: input.forward,
            motion_forward: input.motion_forward,
            h,
            floor: lo,
            children,
            end,
            names,
            guesses,
            warnings: Vec::new(),
            humanoid: true,
            reason: None,
            axes_trusted: true,
            lateral: Vec3::X,
            midpoint: Vec3::ZERO,
            partial: false,
            missing: Vec::new(),
        }
    }

    /// Up directions the skeleton's own leg candidates give, beyond the one tried: for every
    /// joint with two mirror-symmetric child chains that both run the same way from their roots
    /// (legs), from their ends towards their roots; in a partial pass also, for two that part
    /// sideways (arms), along the farthest-reaching chain between them (a neck). At most four,
    /// each more than 25° from the given up.
    fn body_ups(&self) -> Vec<Vec3> {
        let mut ups: Vec<(f32, Vec3)> = Vec::new();
        for j in 0..self.s.len() {
            let kids = &self.children[j];
            for (x, &a) in kids.iter().enumerate() {
                for &b in &kids[x + 1..] {
                    if self.size(a) < 3 || self.size(b) < 3 || self.symmetry(a, b, j) < 0.6 {
                        continue;
                    }
                    let end = |c: usize| self.main_path(c).last().map_or(self.p[c], |&e| self.p[e]);
                    let (ea, eb) = (end(a) - self.p[a], end(b) - self.p[b]);
                    let along = (ea + eb) * 0.5;
                    let reach = ea.length().max(eb.length()).max(1e-6);
                    let up = -along.normalize();
                    let up = if along.length() < 0.7 * reach {
                        // Parting sideways (arms): in a partial pass, up runs along the chain
                        // between them that reaches farthest (the neck and head).
                        let third = kids
                            .iter()
                            .copied()
                            .filter(|&c| c != a && c != b)
                            .max_by(|&x, &y| self.reach(x, self.p[j]).total_cmp(&self.reach(y, self.p[j])));
                        match third.filter(|_| self.partial) {
                            Some(c) => (end(c) - self.p[j]).normalize_or_zero(),
                            None => continue,
                        }
                    } else {
                        up
                    };
                    if up != Vec3::ZERO
                        && up.angle_between(self.up) > 25f32.to_radians()
                        && ups.iter().all(|(_, u)| u.angle_between(up) > 10f32.to_radians())
                    {
                        ups.push((reach, up));
                    }
                }
            }
        }
        ups.sort_by(|a, b| b.0.total_cmp(&a.0));
        ups.into_iter().take(4).map(|(_, u)| u).collect()
    }

    /// The report of what the steps found. A partial map's reason says what the humanoid test
    /// found and what is missing.
    fn finish(self) -> MappingReport {
        let mut reason = self.reason;
        if self.partial && self.guesses.iter().any(|g| g.joint.is_some()) {
            let missing =
                if self.missing.is_empty() { String::new() } else { format!("; missing: {}", self.missing.join(", ")) };
            reason = Some(format!(
                "{}{missing}; a partial map of the bones found is given",
                reason.as_deref().unwrap_or("the humanoid test failed")
            ));
        }
        MappingReport { humanoid: self.humanoid, reason, bones: self.guesses, warnings: self.warnings }
    }

    /// Whether a failed full pass may be followed by a partial one: not for a skeleton too small
    /// to be a body, nor for a many-legged animal (whose front legs would be mapped as arms).
    fn partial_allowed(&self) -> bool {
        let r = self.reason.as_deref().unwrap_or("");
        !self.humanoid && !r.starts_with("no skeleton") && !r.starts_with("only ") && !r.contains("not a biped")
    }

    /// Marks the skeleton as not a humanoid; the first reason given is kept.
    fn not_humanoid(&mut self, why: impl Into<String>) {
        self.humanoid = false;
        if self.reason.is_none() {
            self.reason = Some(why.into());
        }
    }

    /// Sets the guess of the canonical bone `name` (confidence clamped to 0..=1; a runner-up equal
    /// to the joint is dropped).
    fn set(&mut self, name: &str, joint: Option<usize>, confidence: f32, runner_up: Option<usize>, reason: String) {
        let Some(b) = bone(name) else { return };
        let g = &mut self.guesses[b];
        g.joint = joint;
        g.confidence = confidence.clamp(0.0, 1.0);
        g.runner_up = runner_up.filter(|r| Some(*r) != joint);
        g.reason = reason;
    }

    /// The steps, in order (see the module documentation). In a partial pass a missing leg, arm
    /// or head is noted and the steps go on with what exists.
    fn run(&mut self) {
        let n = self.s.len();
        if n <= 1 {
            self.not_humanoid("no skeleton: the file has no joints to map (a static or morph-animated model)");
            self.partial = false;
            return;
        }
        if n < 8 {
            self.not_humanoid(format!(
                "only {n} joints: a humanoid needs at least hips, spine, head, two arms and two legs"
            ));
            self.partial = false;
            return;
        }
        let Some(hips) = self.find_hips() else {
            return;
        };
        self.set_sagittal_plane(hips.joint, &hips.legs, &[]);
        let Some((chest, arm_roots, arm_q)) = self.find_arm_roots(&hips) else {
            return;
        };
        self.set_sagittal_plane(hips.joint, &hips.legs, &arm_roots);
        let head_chain = self.head_chain(chest, &arm_roots);
        if head_chain.is_none() {
            self.not_humanoid("no head above the shoulders");
            if !self.partial {
                return;
            }
            self.missing.push("the head".into());
        }

        // Limb chains (side-agnostic), then left / right from their geometry.
        let Some(mut legs) = self.limb_picks(&hips.legs, Self::leg_pick, "the legs have no thigh, knee and ankle")
        else {
            return;
        };
        let Some(mut arms) = self.limb_picks(&arm_roots, Self::arm_pick, "the arms have no upper arm, elbow and wrist")
        else {
            return;
        };
        // Mirror-symmetric limbs take the same joints along their chains.
        for (picks, q) in [(&mut legs, hips.leg_q), (&mut arms, arm_q)] {
            if let [(_, a), (_, b)] = picks.as_mut_slice()
                && q > 0.6
            {
                self.symmetric_choice(a, b);
            }
        }
        let refs = |v: &[(usize, scoring::Pick)]| -> (Vec<usize>, Vec<scoring::Pick>) { v.iter().cloned().unzip() };
        let ((leg_roots, leg_picks), (arm_roots, arm_picks)) = (refs(&legs), refs(&arms));
        let (legs_swapped, arms_swapped, side_conf) = self.sides(
            &leg_picks.iter().collect::<Vec<_>>(),
            &arm_picks.iter().collect::<Vec<_>>(),
            &leg_roots,
            &arm_roots,
        );

        // Hips.
        self.assign_hips(&hips);

        // Neck, head, spine chain.
        if let Some(chain) = &head_chain {
            let (neck, head) = self.neck_and_head(chest, chain);
            self.spine_chain(hips.joint, neck.or(head));
            if let Some(h) = head {
                self.map_face(h);
            }
        }

        // Limbs: the first chain is the left one unless swapped.
        let arm_conf = (0.5 + 0.5 * arm_q).min(1.0) * side_conf;
        for (k, pick) in leg_picks.iter().enumerate() {
            self.assign_leg(limb_side(k, legs_swapped), pick, side_conf);
        }
        for (k, pick) in arm_picks.iter().enumerate() {
            let side = limb_side(k, arms_swapped);
            if let Some(h) = self.assign_arm(side, pick, arm_conf) {
                self.map_fingers(side, h);
            }
        }
    }

    /// The chest and the arm roots: the mirror-symmetric pair ([`Self::find_arms`]); in a
    /// partial pass without one, the single arm off the legs' sagittal plane.
    fn find_arm_roots(&mut self, hips: &torso::Hips) -> Option<(usize, Vec<usize>, f32)> {
        let pair = self.find_arms(hips.upper);
        // A partial pass takes a pair only where both are arms (not two breasts or locks of hair
        // beside the one arm left).
        let arms =
            |&(_, a, b, _): &(usize, usize, usize, f32)| self.arm_pick(a).is_some() && self.arm_pick(b).is_some();
        match pair {
            Some(p) if !self.partial || arms(&p) => return Some((p.0, vec![p.1, p.2], p.3)),
            _ => {}
        }
        self.not_humanoid("no pair of arms branches from the spine");
        if !self.partial {
            return None;
        }
        let Some((chest, arm)) = self.single_arm(hips.upper) else {
            return pair.map(|(chest, a, b, q)| (chest, vec![a, b], q));
        };
        self.missing.push("one arm (no mirror-symmetric pair of arms branches from the spine)".into());
        Some((chest, vec![arm], 0.0))
    }

    /// The limb hypotheses of every root. A root without one stops the steps, or in a partial
    /// pass is noted missing and left out.
    fn limb_picks(
        &mut self,
        roots: &[usize],
        pick: fn(&Self, usize) -> Option<scoring::Pick>,
        why: &str,
    ) -> Option<Vec<(usize, scoring::Pick)>> {
        let picks: Vec<(usize, scoring::Pick)> = roots.iter().filter_map(|&r| pick(self, r).map(|p| (r, p))).collect();
        if picks.len() < roots.len() {
            self.not_humanoid(why);
            if !self.partial {
                return None;
            }
            for &r in roots.iter().filter(|r| !picks.iter().any(|(p, _)| p == *r)) {
                self.missing.push(format!("the chain at {:?} ({why})", self.s.name(r)));
            }
        }
        Some(picks)
    }
}

/// The side of the `k`-th chain of a limb pair (the first is the left one unless swapped).
fn limb_side(k: usize, swapped: bool) -> Side {
    if (k == 0) != swapped { Side::Left } else { Side::Right }
}
