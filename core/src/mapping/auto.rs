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

use glam::Vec3;

use super::{
    names::{self, NameInfo, Part},
    profile::{Bone, HUMANOID, Side, bone},
};
use crate::skeleton::{JointIndex, Skeleton};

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
    m.finish()
}

/// A candidate assignment with its cost (lower is better).
#[derive(Clone, Debug)]
struct Hyp {
    joints: Vec<usize>,
    cost: f32,
}

/// The scored hypotheses for one limb chain.
#[derive(Clone, Debug)]
struct Pick {
    path: Vec<usize>,
    hyps: Vec<Hyp>,
    best: usize,
}

impl Pick {
    fn joint(&self, i: usize) -> usize {
        self.hyps[self.best].joints[i]
    }
}

struct Mapper<'a> {
    s: &'a Skeleton,
    p: Vec<Vec3>,
    tip: Vec<Option<Vec3>>,
    up: Vec3,
    forward_hint: Option<Vec3>,
    motion_forward: Option<Vec3>,
    h: f32,
    floor: f32,
    children: Vec<Vec<usize>>,
    end: Vec<usize>,
    names: Vec<NameInfo>,
    guesses: Vec<BoneGuess>,
    warnings: Vec<String>,
    humanoid: bool,
    reason: Option<String>,
    /// Sagittal-plane normal (points to one side) and a point on it.
    lateral: Vec3,
    midpoint: Vec3,
}

fn up_of(v: Vec3, up: Vec3) -> f32 {
    v.dot(up)
}

impl<'a> Mapper<'a> {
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
            lateral: Vec3::X,
            midpoint: Vec3::ZERO,
        }
    }

    fn finish(self) -> MappingReport {
        MappingReport { humanoid: self.humanoid, reason: self.reason, bones: self.guesses, warnings: self.warnings }
    }

    fn not_humanoid(&mut self, why: impl Into<String>) {
        self.humanoid = false;
        if self.reason.is_none() {
            self.reason = Some(why.into());
        }
    }

    fn set(&mut self, name: &str, joint: Option<usize>, confidence: f32, runner_up: Option<usize>, reason: String) {
        let Some(b) = bone(name) else { return };
        let g = &mut self.guesses[b];
        g.joint = joint;
        g.confidence = confidence.clamp(0.0, 1.0);
        g.runner_up = runner_up.filter(|r| Some(*r) != joint);
        g.reason = reason;
    }

    // ----- Geometry helpers ---------------------------------------------------------------

    fn subtree(&self, j: usize) -> std::ops::Range<usize> {
        j..self.end[j]
    }

    fn points_of(&self, j: usize) -> impl Iterator<Item = Vec3> + '_ {
        self.subtree(j).flat_map(move |k| std::iter::once(self.p[k]).chain(self.tip[k]))
    }

    /// Farthest distance from `from` over the subtree of `j` (joints and end sites).
    fn reach(&self, j: usize, from: Vec3) -> f32 {
        self.points_of(j).map(|q| q.distance(from)).fold(0.0, f32::max)
    }

    fn lowest(&self, j: usize) -> f32 {
        self.points_of(j).map(|q| up_of(q, self.up) - self.floor).fold(f32::INFINITY, f32::min)
    }

    fn highest(&self, j: usize) -> f32 {
        self.points_of(j).map(|q| up_of(q, self.up) - self.floor).fold(f32::NEG_INFINITY, f32::max)
    }

    fn centroid(&self, j: usize) -> Vec3 {
        let (mut s, mut c) = (Vec3::ZERO, 0.0);
        for q in self.points_of(j) {
            s += q;
            c += 1.0;
        }
        if c > 0.0 { s / c } else { self.p[j] }
    }

    fn horizontal(&self, v: Vec3) -> Vec3 {
        v - self.up * v.dot(self.up)
    }

    fn helper(&self, j: usize) -> bool {
        self.names[j].is_helper()
    }

    /// Number of joints in the subtree of `j`.
    fn size(&self, j: usize) -> usize {
        self.end[j] - j
    }

    /// Main path from `j`: follow the child with the largest subtree (ties: farther reach),
    /// preferring non-helper children.
    fn main_path(&self, j: usize) -> Vec<usize> {
        let mut path = vec![j];
        let mut cur = j;
        while !self.children[cur].is_empty() {
            let from = self.p[cur];
            let next = self.children[cur].iter().copied().max_by(|&a, &b| {
                let ka = (!self.helper(a), self.size(a));
                let kb = (!self.helper(b), self.size(b));
                ka.cmp(&kb).then(self.reach(a, from).total_cmp(&self.reach(b, from)))
            });
            let Some(nx) = next else { break };
            path.push(nx);
            cur = nx;
        }
        path
    }

    /// Distances from `from` to each joint of a path, cumulative along the bones.
    fn profile(&self, path: &[usize], from: Vec3) -> Vec<f32> {
        let mut acc = 0.0;
        let mut prev = from;
        path.iter()
            .map(|&k| {
                acc += self.p[k].distance(prev);
                prev = self.p[k];
                acc
            })
            .collect()
    }

    /// How mirror-symmetric two sibling subtrees under `parent` are, 0..1 (pose independent:
    /// reach, joint counts and bone-length profiles along the main paths).
    fn symmetry(&self, a: usize, b: usize, parent: usize) -> f32 {
        let from = self.p[parent];
        let (pa, pb) = (self.main_path(a), self.main_path(b));
        let diff = pa.len().abs_diff(pb.len());
        // A chain that stops at a leaf where its mirror carries on (a hand modelled without
        // fingers on one side) may still be the mirror of the other's first part: then the
        // reaches compare over that part.
        let (shorter, longer) = if pa.len() <= pb.len() { (&pa, &pb) } else { (&pb, &pa) };
        let truncated = diff > 2 && shorter.last().is_some_and(|&e| self.children[e].is_empty()) && shorter.len() >= 3;
        if diff > 2 && !truncated {
            return 0.0;
        }
        let (ra, rb) = if truncated {
            let end = |p: &[usize]| p.get(shorter.len() - 1).map_or(0.0, |&e| self.p[e].distance(from));
            (end(shorter), end(longer))
        } else {
            (self.reach(a, from), self.reach(b, from))
        };
        let r = ra.max(rb);
        if r <= 0.0 || ra.min(rb) / r < 0.75 {
            return 0.0;
        }
        let diff_penalty = if diff > 2 { 0.7 * (1.0 - 0.15 * 2.0) } else { 1.0 - 0.15 * diff as f32 };
        let (la, lb) = (self.profile(&pa, from), self.profile(&pb, from));
        let k = la.len().min(lb.len());
        let err: f32 = (0..k).map(|i| (la[i] - lb[i]).abs()).sum::<f32>() / (k.max(1) as f32 * r);
        let sizes = self.size(a).min(self.size(b)) as f32 / self.size(a).max(self.size(b)) as f32;
        let mut q = (1.0 - err * 4.0).max(0.0) * (0.7 + 0.3 * sizes) * diff_penalty;
        // Names: the same named side on both is a contradiction; opposite sides support.
        match (self.names[a].side, self.names[b].side) {
            (Some(x), Some(y)) if x == y => q *= 0.5,
            (Some(x), Some(y)) if x != y => q = (q + 0.1).min(1.0),
            (Some(_), None) | (None, Some(_)) => q *= 0.85,
            _ => {}
        }
        q
    }

    fn lateral_dist(&self, j: usize) -> f32 {
        (self.p[j] - self.midpoint).dot(self.lateral).abs()
    }

    /// Distance of `x` from the segment `a`-`b`.
    fn off_segment(&self, x: usize, a: usize, b: usize) -> f32 {
        let (pa, pb, px) = (self.p[a], self.p[b], self.p[x]);
        let d = pb - pa;
        let t = if d.length_squared() > 0.0 { ((px - pa).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
        px.distance(pa + d * t)
    }

    /// Name evidence for `j` being `part`: negative supports, positive contradicts.
    fn name_cost(&self, j: usize, part: Part, rivals: &[Part]) -> f32 {
        let n = &self.names[j];
        let mut c = 0.0;
        let says = |p: Part| {
            n.says(p)
                || (p == Part::UpperLeg && n.says(Part::Hips) && n.side.is_some())
                || (p == Part::Hand && n.says(Part::Hand))
        };
        if says(part) {
            c -= 0.45;
            // "LeftShoulder" may be a clavicle or an upper arm: weaker.
            if n.parts.len() > 1 && n.parts.first() != Some(&part) {
                c += 0.2;
            }
        } else if rivals.iter().any(|r| says(*r)) {
            c += 0.35;
        }
        if n.is_helper() {
            c += 0.6;
        }
        c
    }

    // ----- The search ---------------------------------------------------------------------

    fn run(&mut self) {
        let n = self.s.len();
        if n < 8 {
            self.not_humanoid(format!(
                "only {n} joints: a humanoid needs at least hips, spine, head, two arms and two legs"
            ));
            return;
        }
        let Some((hips, leg_a, leg_b, leg_q)) = self.find_legs() else {
            return;
        };
        // When the legs hang from a joint that carries nothing else (a pelvis helper beside the
        // spine), the hips is the nearest ancestor that also carries the upper body.
        let mut hips = hips;
        let mut upper = self.upper_body(hips, leg_a, leg_b);
        while upper.is_none() {
            let Some(par) = self.s.parent(hips) else { break };
            let from_child = hips;
            hips = par;
            upper = self.upper_body(hips, from_child, from_child);
        }
        let Some(upper) = upper else {
            self.not_humanoid(format!("no spine above the legs at {:?}", self.s.name(hips)));
            return;
        };
        // 3ds Max Biped hangs the thighs from the first spine joint, under a pelvis joint at
        // nearly the same place: when the legs' parent is named spine and its only parent is a
        // joint named pelvis or hips right beside it, that one is the hips.
        let mut hips_note = "";
        let mut hips_runner = None;
        if let Some(q) = self.s.parent(hips)
            && self.children[q].iter().filter(|&&c| !self.helper(c)).count() == 1
            && self.names[q].says(Part::Hips)
            && !self.names[hips].says(Part::Hips)
            && self.names[hips].says(Part::Spine)
            && self.p[q].distance(self.p[hips]) < 0.1 * self.h
        {
            hips_runner = Some(hips);
            hips = q;
            hips_note = "; the pelvis above the spine joint the legs hang from (Biped)";
        }
        let Some((chest, arm_a, arm_b, arm_q)) = self.find_arms(upper) else {
            self.not_humanoid("no pair of arms branches from the spine");
            return;
        };
        // Sagittal plane from the arm roots' second joints and the leg roots (pose independent).
        self.midpoint = self.p[hips];
        let la = self.horizontal(self.centroid(leg_a) - self.centroid(leg_b));
        let aa = self.horizontal(self.centroid(arm_a) - self.centroid(arm_b));
        let lat = if la.length() > 1e-6 { la.normalize() } else { aa.normalize_or(Vec3::X) };
        self.lateral = lat;
        let Some(head_chain) = self.head_chain(chest, arm_a, arm_b) else {
            self.not_humanoid("no head above the shoulders");
            return;
        };

        // Limb chains (side-agnostic), then left / right from their geometry.
        let (Some(pla), Some(plb)) = (self.leg_pick(leg_a), self.leg_pick(leg_b)) else {
            self.not_humanoid("the legs have no thigh, knee and ankle");
            return;
        };
        let (Some(paa), Some(pab)) = (self.arm_pick(arm_a), self.arm_pick(arm_b)) else {
            self.not_humanoid("the arms have no upper arm, elbow and wrist");
            return;
        };
        let (mut pla, mut plb, mut paa, mut pab) = (pla, plb, paa, pab);
        // Mirror-symmetric limbs take the same joints along their chains.
        if leg_q > 0.9 {
            symmetric_choice(&mut pla, &mut plb);
        }
        if arm_q > 0.9 {
            symmetric_choice(&mut paa, &mut pab);
        }
        let (legs_swapped, arms_swapped, side_conf) =
            self.sides([&pla, &plb], [&paa, &pab], [leg_a, leg_b], [arm_a, arm_b]);
        let (left_leg, right_leg) = if legs_swapped { (plb, pla) } else { (pla, plb) };
        let (left_arm, right_arm) = if arms_swapped { (pab, paa) } else { (paa, pab) };

        // Hips.
        let hips_name = if self.names[hips].says(Part::Hips) { "; name agrees" } else { "" };
        self.set(
            "hips",
            Some(hips),
            0.55 + 0.4 * leg_q + if hips_name.is_empty() { 0.0 } else { 0.05 },
            hips_runner.or(self.s.parent(hips)).or(Some(upper)),
            format!("parent of the two mirror-symmetric leg chains (symmetry {leg_q:.2}){hips_name}{hips_note}"),
        );

        // Neck, head, spine chain.
        let (neck, head) = self.neck_and_head(chest, &head_chain);
        self.spine_chain(hips, neck.or(head));

        // Limbs.
        let arm_conf = (0.5 + 0.5 * arm_q).min(1.0) * side_conf;
        self.assign_leg(Side::Left, &left_leg, side_conf);
        self.assign_leg(Side::Right, &right_leg, side_conf);
        let lh = self.assign_arm(Side::Left, &left_arm, arm_conf);
        let rh = self.assign_arm(Side::Right, &right_arm, arm_conf);
        if let Some(h) = lh {
            self.map_fingers(Side::Left, h);
        }
        if let Some(h) = rh {
            self.map_fingers(Side::Right, h);
        }
        if let Some(h) = head {
            self.map_face(h);
        }
    }

    /// Algorithm 1: the joint with two mirror-symmetric children that reach the floor.
    fn find_legs(&mut self) -> Option<(usize, usize, usize, f32)> {
        let n = self.s.len();
        let mut best: Option<(f32, usize, usize, usize)> = None;
        let mut most_legs = (0usize, 0usize);
        for j in 0..n {
            let from = self.p[j];
            // Measured against the joint's own height above the floor, not the whole figure's,
            // so short-legged characters with big heads still have legs.
            let above = up_of(from, self.up) - self.floor;
            if above < 0.15 * self.h {
                continue;
            }
            let kids: Vec<usize> = self.children[j]
                .iter()
                .copied()
                .filter(|&c| self.reach(c, from) >= 0.45 * above && self.lowest(c) <= 0.7 * above)
                .collect();
            let floor_kids = kids.iter().filter(|&&c| self.lowest(c) <= 0.25 * above).count();
            if floor_kids > most_legs.0 {
                most_legs = (floor_kids, j);
            }
            for x in 0..kids.len() {
                for y in x + 1..kids.len() {
                    let (a, b) = (kids[x], kids[y]);
                    let q = self.symmetry(a, b, j);
                    if q < 0.35 {
                        continue;
                    }
                    // Legs end at the floor.
                    let low = self.lowest(a).max(self.lowest(b)) / above;
                    let score = q - low;
                    if best.is_none_or(|bst| score > bst.0) {
                        best = Some((score, j, a, b));
                    }
                }
            }
        }
        let Some((_, hips, a, b)) = best else {
            self.not_humanoid("no pair of mirror-symmetric legs reaching the floor");
            return None;
        };
        // Four or more floor-reaching limbs under one joint: a quadruped, crab or spider.
        if most_legs.0 >= 4 {
            self.not_humanoid(format!(
                "{} limbs reach the floor from {:?}: not a biped",
                most_legs.0,
                self.s.name(most_legs.1)
            ));
            return None;
        }
        let q = self.symmetry(a, b, hips);
        Some((hips, a, b, q))
    }

    /// The hips child that carries the upper body (largest subtree that is not a leg).
    fn upper_body(&self, hips: usize, a: usize, b: usize) -> Option<usize> {
        let hips_h = up_of(self.p[hips], self.up) - self.floor;
        self.children[hips]
            .iter()
            .copied()
            .filter(|&c| c != a && c != b && self.highest(c) > hips_h + 0.2 * self.h)
            .max_by_key(|&c| self.size(c))
    }

    /// Algorithm 2: the mirror-symmetric pair of long chains nearest the hips in the upper body.
    fn find_arms(&self, upper: usize) -> Option<(usize, usize, usize, f32)> {
        let depths = self.s.depths();
        let mut best: Option<(usize, f32, usize, usize, usize, f32)> = None;
        for min_reach in [0.2, 0.12] {
            for j in self.subtree(upper) {
                let from = self.p[j];
                let kids: Vec<usize> =
                    self.children[j].iter().copied().filter(|&c| self.reach(c, from) >= min_reach * self.h).collect();
                for x in 0..kids.len() {
                    for y in x + 1..kids.len() {
                        let (a, b) = (kids[x], kids[y]);
                        let q = self.symmetry(a, b, j);
                        if q < 0.35 {
                            continue;
                        }
                        // Arms hang from the upper body, not from the top of the head.
                        // Nearest the hips first, then the most symmetric pair.
                        if best.is_none_or(|bst| (depths[j], -q) < (bst.0, bst.1)) {
                            best = Some((depths[j], -q, j, a, b, q));
                        }
                    }
                }
            }
            if best.is_some() {
                break;
            }
        }
        best.map(|(_, _, j, a, b, q)| (j, a, b, q))
    }

    /// The chain from the chest that rises highest (neck and head), excluding the arms.
    fn head_chain(&self, chest: usize, arm_a: usize, arm_b: usize) -> Option<Vec<usize>> {
        let top = self.children[chest]
            .iter()
            .copied()
            .filter(|&c| c != arm_a && c != arm_b)
            .max_by(|&x, &y| self.highest(x).total_cmp(&self.highest(y)))?;
        // Above the chest; or, for a hunched character whose head hangs forward at shoulder
        // height, a chain named neck or head that does not drop below the chest by much.
        let named = |j: usize| self.names[j].says(Part::Neck) || self.names[j].says(Part::Head);
        let chest_h = up_of(self.p[chest], self.up) - self.floor;
        let named_chain = named(top) || self.children[top].iter().any(|&c| named(c));
        if self.highest(top) <= chest_h && !(named_chain && self.highest(top) > chest_h - 0.15 * self.h) {
            return None;
        }
        // Follow the single child upward; stop where the chain branches (the head, where eyes,
        // jaw, face or hair start), where it turns down, or at its end.
        let mut chain = vec![top];
        let mut cur = top;
        loop {
            let kids: Vec<usize> = self.children[cur]
                .iter()
                .copied()
                .filter(|&c| !self.helper(c) || !self.children[c].is_empty())
                .collect();
            if self.head_branches(cur) >= 2 || kids.is_empty() {
                break;
            }
            // The child that carries on (the longest), past short helper stubs.
            let Some(nx) =
                kids.iter().copied().max_by(|&a, &b| self.reach(a, self.p[cur]).total_cmp(&self.reach(b, self.p[cur])))
            else {
                break;
            };
            if up_of(self.p[nx] - self.p[cur], self.up) < -0.01 * self.h || self.names[nx].says(Part::Eye) {
                break;
            }
            chain.push(nx);
            cur = nx;
        }
        Some(chain)
    }

    /// Children of a neck-chain joint that start something (eyes, jaw, face, hair, the head):
    /// helpers and stubs shorter than 2 % of the height do not count.
    fn head_branches(&self, j: usize) -> usize {
        let named_helpers = self.children[j].iter().filter(|&&c| self.helper(c) && self.children[c].is_empty()).count();
        self.children[j]
            .iter()
            .filter(|&&c| {
                (!self.helper(c) || !self.children[c].is_empty()) && self.reach(c, self.p[j]) >= 0.02 * self.h
            })
            .count()
            + named_helpers.min(1) * usize::from(self.children[j].len() >= 3)
    }

    fn neck_and_head(&mut self, chest: usize, chain: &[usize]) -> (Option<usize>, Option<usize>) {
        // A single joint named neck (and not head): the rig has a neck but no head joint.
        if let [only] = chain
            && self.names[*only].says(Part::Neck)
            && !self.names[*only].says(Part::Head)
        {
            self.set(
                "neck",
                Some(*only),
                0.8,
                None,
                "the only joint above the arms, named neck (no head joint)".into(),
            );
            return (Some(*only), None);
        }
        // Head by name: a non-helper joint named head.
        let named = chain.iter().copied().find(|&c| self.names[c].says(Part::Head) && !self.helper(c));
        // Head by structure: the chain was followed up to where it branches (eyes, jaw, face,
        // hair); a chain that ends in a leaf ends either at the head (its End Site or nothing
        // above it) or at a head-top marker a head's height above the real head.
        let last = chain[chain.len() - 1];
        let branches = self.head_branches(last);
        let is_leaf = self.children[last].is_empty();
        let tip = self.tip[last].map_or(0.0, |t| t.distance(self.p[last]));
        let bone = self.s.parent(last).map_or(0.0, |p| self.p[last].distance(self.p[p]));
        let (geometric, geo_conf, geo_why) = if branches >= 2 {
            (last, 0.75, "where the eyes, jaw or face branch at the top of the neck chain")
        } else if is_leaf && chain.len() >= 2 && tip < 0.03 * self.h && (bone > 0.105 * self.h || bone < 0.01 * self.h)
        {
            // A head-top marker a head's height above the head, or a zero-length end marker.
            (chain[chain.len() - 2], 0.45, "below the end marker at the top of the neck chain")
        } else {
            (last, 0.45, "the end of the neck chain")
        };
        let (head, head_conf, why) = match named {
            Some(a) if a == geometric => (a, 0.95, "named head, where the neck chain ends or branches"),
            Some(a) => (a, 0.8, "named head"),
            None => (geometric, geo_conf, geo_why),
        };
        let head_idx = chain.iter().position(|&c| c == head).unwrap_or(0);
        let runner = if head_idx + 1 < chain.len() {
            Some(chain[head_idx + 1])
        } else {
            chain.get(head_idx.wrapping_sub(1)).copied()
        };
        // Neck: the first joint above the chest when the head is not right there. When the arms
        // branch from the neck itself (Biped, some Biovision files), the chest joint is the neck.
        let mut neck = if head_idx > 0 { Some(chain[0]) } else { None };
        let mut neck_why = "first joint above the arms".to_string();
        if neck.is_none() {
            let d = self.p[head].distance(self.p[chest]) / self.h;
            let named_neck = self.names[chest].says(Part::Neck);
            if named_neck || (d < 0.07 && !self.names[chest].says(Part::Chest) && !self.names[chest].says(Part::Spine))
            {
                neck = Some(chest);
                neck_why = "the arms branch from it just below the head".into();
            }
        }
        self.set("head", Some(head), head_conf, runner, why.into());
        if let Some(nk) = neck {
            let named = self.names[nk].says(Part::Neck);
            let conf = if named {
                0.9
            } else if head_conf >= 0.7 {
                0.65
            } else {
                0.45
            };
            let runner = if head_idx > 1 { Some(chain[1]) } else { self.s.parent(nk) };
            self.set("neck", Some(nk), conf, runner, format!("{neck_why}{}", if named { "; name agrees" } else { "" }));
        }
        (neck, Some(head))
    }

    /// Spine, chest and upper chest from the joints strictly between hips and `top` (the neck,
    /// or the head when there is no neck): 1 -> spine; 2 -> spine, chest; 3 -> spine, chest,
    /// upper chest; 4+ -> first, middle (upper of two), last.
    fn spine_chain(&mut self, hips: usize, top: Option<usize>) {
        let Some(top) = top else { return };
        let mut chain = Vec::new();
        let mut cur = self.s.parent(top);
        while let Some(c) = cur {
            if c == hips {
                break;
            }
            chain.push(c);
            cur = self.s.parent(c);
        }
        if cur != Some(hips) {
            return;
        }
        chain.reverse();
        let n = chain.len();
        let why = |role: &str| format!("{role} of the {n} joints between hips and neck");
        match n {
            0 => {}
            1 => self.set("spine", Some(chain[0]), 0.9, None, why("the only one")),
            2 => {
                self.set("spine", Some(chain[0]), 0.9, Some(chain[1]), why("lower"));
                self.set("chest", Some(chain[1]), 0.85, Some(chain[0]), why("upper"));
            }
            3 => {
                self.set("spine", Some(chain[0]), 0.9, Some(chain[1]), why("first"));
                self.set("chest", Some(chain[1]), 0.85, Some(chain[2]), why("middle"));
                self.set("upperChest", Some(chain[2]), 0.85, Some(chain[1]), why("last"));
            }
            _ => {
                let mid = n / 2;
                let even = n % 2 == 0;
                self.set("spine", Some(chain[0]), 0.85, Some(chain[1]), why("first"));
                // Two middles: a name that says chest on one of them (and not the other) breaks
                // the tie.
                let chest_named = |j: usize| self.names[j].says(Part::Chest);
                let (pick, other, conf, role, named) = if !even {
                    (chain[mid], chain[mid + 1], 0.7, "middle", None)
                } else {
                    match (chest_named(chain[mid - 1]), chest_named(chain[mid])) {
                        (true, false) => {
                            (chain[mid - 1], chain[mid], adjust(0.45, Some(true)), "lower middle", Some(true))
                        }
                        (false, true) => {
                            (chain[mid], chain[mid - 1], adjust(0.45, Some(true)), "upper middle", Some(true))
                        }
                        _ => (chain[mid], chain[mid - 1], 0.45, "upper middle (the lower middle is as good)", None),
                    }
                };
                self.set("chest", Some(pick), conf, Some(other), format!("{}{}", why(role), suffix(named)));
                self.set("upperChest", Some(chain[n - 1]), 0.8, Some(chain[n - 2]), why("last"));
            }
        }
    }

    /// Left/right: left = up × forward. Forward from the toes (foot to the next joint or to
    /// the foot's end site), else from the motion (knees bend forward, elbows backward), else
    /// from the knee and elbow bend in this pose, else the file's axes; names break ties and
    /// are overruled (with a warning) when they contradict the geometry.
    /// Returns (legs swapped, arms swapped, confidence factor); "not swapped" means chain a is
    /// the left one.
    fn sides(
        &mut self,
        legs: [&Pick; 2],
        arms: [&Pick; 2],
        leg_roots: [usize; 2],
        arm_roots: [usize; 2],
    ) -> (bool, bool, f32) {
        let mut toes = Vec3::ZERO;
        let mut bend = Vec3::ZERO;
        for leg in legs {
            let (u, k, f) = (leg.joint(0), leg.joint(1), leg.joint(2));
            let fi = leg.path.iter().position(|&x| x == f).unwrap_or(0);
            let toe_pt = leg.path.get(fi + 1).map(|&t| self.p[t]).or(self.tip[f]);
            if let Some(t) = toe_pt {
                let v = t - self.p[f];
                // Only a mostly horizontal foot bone says where the toes point.
                if self.horizontal(v).length() > 0.5 * v.length() {
                    toes += self.horizontal(v);
                }
            }
            bend += self.horizontal(self.p[k] - (self.p[u] + self.p[f]) * 0.5) * 2.0;
        }
        for arm in arms {
            let (u, e, w) = (arm.joint(0), arm.joint(1), arm.joint(2));
            bend -= self.horizontal(self.p[e] - (self.p[u] + self.p[w]) * 0.5);
        }
        let (fwd, strength, source): (Vec3, f32, &str) = if toes.length() >= 0.04 * self.h {
            (toes, 0.95, "toes")
        } else if let Some(m) = self.motion_forward.filter(|m| self.horizontal(*m).length() > 1e-6) {
            (self.horizontal(m), 0.9, "knee bend over the motion")
        } else if bend.length() >= 0.015 * self.h {
            (bend, 0.75, "knee and elbow bend")
        } else if let Some(f) = self.forward_hint.filter(|f| self.horizontal(*f).length() > 1e-6) {
            (self.horizontal(f), 0.5, "the file's forward axis")
        } else {
            (Vec3::ZERO, 0.0, "nothing")
        };
        let left_axis = self.up.cross(fwd).normalize_or_zero();
        let lat_of =
            |a: usize, b: usize, me: &Self| me.horizontal(me.centroid(a) - me.centroid(b)).dot(left_axis) / me.h;
        let geo_leg = lat_of(leg_roots[0], leg_roots[1], self);
        let geo_arm = lat_of(arm_roots[0], arm_roots[1], self);
        // Names: +1 when chain a is named left (or b right).
        let name_vote = |a: usize, b: usize, me: &Self| -> f32 {
            match (me.side_name(a), me.side_name(b)) {
                (Some(Side::Left), _) | (_, Some(Side::Right)) => 1.0,
                (Some(Side::Right), _) | (_, Some(Side::Left)) => -1.0,
                _ => 0.0,
            }
        };
        let nl = name_vote(leg_roots[0], leg_roots[1], self);
        let na = name_vote(arm_roots[0], arm_roots[1], self);
        let geo_ok = left_axis != Vec3::ZERO && strength > 0.0;
        let decide = |geo: f32, name: f32| -> (bool, f32) {
            if geo_ok && geo.abs() > 0.01 {
                let agree = name == 0.0 || (name > 0.0) == (geo > 0.0);
                (geo > 0.0, if agree { strength.max(if name != 0.0 { 0.95 } else { 0.0 }) } else { strength * 0.8 })
            } else if name != 0.0 {
                (name > 0.0, 0.75)
            } else {
                (true, 0.3)
            }
        };
        let (leg_a_left, leg_conf) = decide(geo_leg, nl);
        let (arm_a_left, arm_conf) = decide(geo_arm, na);
        for (what, geo, name, a_left) in [("legs", geo_leg, nl, leg_a_left), ("arms", geo_arm, na, arm_a_left)] {
            if geo_ok && geo.abs() > 0.01 && name != 0.0 && (name > 0.0) != a_left {
                self.warnings.push(format!(
                    "the names of the {what} say left and right the other way round than the geometry (forward from {source}); the geometry is followed"
                ));
            }
        }
        (!leg_a_left, !arm_a_left, leg_conf.min(arm_conf))
    }

    /// The side named anywhere along a subtree's main path (first that says one).
    fn side_name(&self, j: usize) -> Option<Side> {
        self.main_path(j).iter().take(4).find_map(|&k| self.names[k].side)
    }

    /// Algorithm 3 for legs: (upper leg, knee, ankle) on the main path, then toes.
    fn leg_pick(&self, root: usize) -> Option<Pick> {
        let mut path = self.main_path(root);
        // IK-style rigs: the leg chain stops above the floor and the foot is parented elsewhere
        // (to the root). Take the joint near the floor right below the chain's end as the foot.
        if let Some(&last) = path.last()
            && self.lowest(root) > 0.2 * self.h
        {
            let end = self.p[last];
            let foot = (0..self.s.len())
                .filter(|&j| !self.subtree(root).contains(&j))
                .filter(|&j| up_of(self.p[j], self.up) - self.floor < 0.12 * self.h)
                .filter(|&j| self.horizontal(self.p[j] - end).length() < 0.12 * self.h)
                .min_by(|&a, &b| self.p[a].distance(end).total_cmp(&self.p[b].distance(end)));
            if let Some(f) = foot {
                path.extend(self.main_path(f));
            }
        }
        let mut hyps: Vec<Hyp> = Vec::new();
        for iu in 0..path.len().min(4) {
            for ik in iu + 1..path.len() {
                for ifo in ik + 1..path.len() {
                    let (u, k, f) = (path[iu], path[ik], path[ifo]);
                    let thigh = self.p[k].distance(self.p[u]);
                    let shin = self.p[f].distance(self.p[k]);
                    if thigh < 0.05 * self.h || shin < 0.05 * self.h {
                        continue;
                    }
                    let mut c = ratio_cost(thigh / shin, 1.0) + 0.4 * iu.saturating_sub(1) as f32;
                    c += 0.5 * ((thigh + shin) / (0.47 * self.h)).ln().abs();
                    if self.lateral_dist(u) < 0.025 * self.h {
                        c += 1.0;
                    }
                    for &x in &path[iu + 1..ik] {
                        c += 0.1 + 15.0 * self.off_segment(x, u, k) / self.h;
                    }
                    for &x in &path[ik + 1..ifo] {
                        c += 0.1 + 15.0 * self.off_segment(x, k, f) / self.h;
                    }
                    // The ankle is near the floor end of the leg.
                    let lowest = self.lowest(root);
                    let f_h = up_of(self.p[f], self.up) - self.floor - lowest;
                    c += 2.0 * (f_h / self.h - 0.05).max(0.0);
                    // A chain of four or more from the hip down is thigh, shin, foot and toe: an
                    // ankle at the very end would leave the foot without toes.
                    if ifo + 1 == path.len() && path.len() >= iu + 4 {
                        c += 0.3;
                    }
                    c += self.name_cost(u, Part::UpperLeg, &[Part::LowerLeg, Part::Foot, Part::Hips]);
                    c += self.name_cost(k, Part::LowerLeg, &[Part::UpperLeg, Part::Foot]);
                    c += self.name_cost(f, Part::Foot, &[Part::LowerLeg, Part::Toes]);
                    hyps.push(Hyp { joints: vec![u, k, f], cost: c });
                }
            }
        }
        let best = best_of(&hyps)?;
        Some(Pick { path, hyps, best })
    }

    /// Sets the three bones of a limb chain (upper, lower, end) from the chosen hypothesis, each
    /// with its confidence against the runner-up, adjusted by whether the joint's name agrees.
    fn assign_limb_chain(&mut self, prefix: &str, pick: &Pick, side_conf: f32, roles: [(&str, Part, &str); 3]) {
        let (hyps, best) = (&pick.hyps, pick.best);
        for (i, (role, part, reason)) in roles.into_iter().enumerate() {
            let (conf, runner) = confidence(hyps, best, i);
            let j = hyps[best].joints[i];
            let named = self.name_agrees(j, part);
            let conf = adjust(conf, named) * side_conf;
            self.set(&format!("{prefix}{role}"), Some(j), conf, runner, format!("{reason}{}", suffix(named)));
        }
    }

    fn assign_leg(&mut self, side: Side, pick: &Pick, side_conf: f32) {
        let prefix = if side == Side::Left { "left" } else { "right" };
        let (path, hyps, best) = (&pick.path, &pick.hyps, pick.best);
        self.assign_limb_chain(
            prefix,
            pick,
            side_conf,
            [
                ("UpperLeg", Part::UpperLeg, "start of the leg chain below the hips"),
                ("LowerLeg", Part::LowerLeg, "knee: thigh and shin of similar length"),
                ("Foot", Part::Foot, "ankle at the lower end of the shin"),
            ],
        );
        // Toes: the next joint after the ankle, unless the foot fans out into several toes or
        // that joint is only an end marker.
        let f = hyps[best].joints[2];
        let fi = path.iter().position(|&x| x == f).unwrap_or(0);
        let real_kids: Vec<usize> = self.children[f].iter().copied().filter(|&c| !self.helper(c)).collect();
        if real_kids.len() >= 3 {
            return;
        }
        if let Some(&t) = path.get(fi + 1) {
            let is_leaf = self.children[t].is_empty();
            let len = self.p[t].distance(self.p[f]);
            let end_marker = self.helper(t) && !self.names[t].says(Part::Toes);
            let plausible = len >= 0.02 * self.h && (!is_leaf || self.tip[t].is_some() || !self.names[t].is_helper());
            if !end_marker && plausible {
                let named = self.name_agrees(t, Part::Toes);
                let mut conf = adjust(if is_leaf && self.tip[t].is_none() { 0.55 } else { 0.8 }, named) * side_conf;
                let mut runner_up = path.get(fi + 2).copied();
                let mut reason = format!("the joint after the ankle{}", suffix(named));
                // A second toe link pointing the same way (big toe and the others) leaves the
                // choice open: the artist should confirm it.
                let d = (self.p[t] - self.p[f]).normalize_or_zero();
                if let Some(&other) = real_kids.iter().find(|&&c| c != t) {
                    let od = self.p[other] - self.p[f];
                    if od.length() >= 0.02 * self.h && od.normalize_or_zero().dot(d) > 0.7 {
                        conf = conf.min(0.45);
                        runner_up = Some(other);
                        reason = format!("{reason}; the foot has a second toe joint pointing the same way");
                    }
                }
                self.set(&format!("{prefix}Toes"), Some(t), conf, runner_up, reason);
            }
        }
    }

    fn name_agrees(&self, j: usize, part: Part) -> Option<bool> {
        let n = &self.names[j];
        if n.parts.is_empty() {
            return None;
        }
        let ok = n.says(part) || (part == Part::UpperLeg && n.says(Part::Hips) && n.side.is_some());
        Some(ok)
    }

    /// Algorithm 3 for arms: (upper arm, elbow, wrist) on the main path; the clavicle before.
    /// Returns the hand.
    fn arm_pick(&self, root: usize) -> Option<Pick> {
        let path = self.main_path(root);
        let mut hyps: Vec<Hyp> = Vec::new();
        for iw in 2..path.len() {
            let w = path[iw];
            // Branches that carry something: non-helper children, or helpers with children of their own.
            let real_kids =
                self.children[w].iter().filter(|&&c| !self.helper(c) || !self.children[c].is_empty()).count();
            let last = iw + 1 == path.len();
            let before_leaf = iw + 2 == path.len() && self.children[path[iw + 1]].is_empty();
            let hand_bonus = if real_kids >= 3 {
                -0.6
            } else if real_kids == 2 {
                -0.4
            } else if last || before_leaf {
                0.0
            } else {
                0.5
            };
            for iu in 0..iw.min(4) {
                for ie in iu + 1..iw {
                    let (u, e) = (path[iu], path[ie]);
                    let upper = self.p[e].distance(self.p[u]);
                    let fore = self.p[w].distance(self.p[e]);
                    if upper < 0.04 * self.h || fore < 0.04 * self.h {
                        continue;
                    }
                    // A clavicle may precede the upper arm; more skipped joints are unlikely.
                    let mut c = hand_bonus + ratio_cost(upper / fore, 1.15) + 0.4 * iu.saturating_sub(1) as f32;
                    c += 0.5 * ((upper + fore) / (0.33 * self.h)).ln().abs();
                    if self.lateral_dist(u) < 0.045 * self.h {
                        c += 1.0;
                    }
                    for &x in &path[iu + 1..ie] {
                        c += 0.1 + 15.0 * self.off_segment(x, u, e) / self.h;
                    }
                    for &x in &path[ie + 1..iw] {
                        c += 0.1 + 15.0 * self.off_segment(x, e, w) / self.h;
                    }
                    c += self.name_cost(u, Part::UpperArm, &[Part::LowerArm, Part::Hand]);
                    c += self.name_cost(e, Part::LowerArm, &[Part::UpperArm, Part::Hand]);
                    c += self.name_cost(w, Part::Hand, &[Part::LowerArm, Part::UpperArm]);
                    hyps.push(Hyp { joints: vec![u, e, w], cost: c });
                }
            }
        }
        let best = best_of(&hyps)?;
        Some(Pick { path, hyps, best })
    }

    fn assign_arm(&mut self, side: Side, pick: &Pick, side_conf: f32) -> Option<usize> {
        let prefix = if side == Side::Left { "left" } else { "right" };
        let (path, hyps, best) = (&pick.path, &pick.hyps, pick.best);
        self.assign_limb_chain(
            prefix,
            pick,
            side_conf,
            [
                ("UpperArm", Part::UpperArm, "start of the arm proper, off the mid-line"),
                ("LowerArm", Part::LowerArm, "elbow: upper arm a little longer than the forearm"),
                ("Hand", Part::Hand, "wrist: where the fingers branch or the arm ends"),
            ],
        );
        // No wrist joint: the finger chains branch from the forearm itself (the chosen "wrist"
        // is then only the start of one finger).
        let (e, w) = (hyps[best].joints[1], hyps[best].joints[2]);
        let branches =
            |j: usize| self.children[j].iter().filter(|&&c| !self.helper(c) || !self.children[c].is_empty()).count();
        let mut finger_root = w;
        if branches(e) >= 3 && branches(w) < 2 {
            self.set(
                &format!("{prefix}Hand"),
                None,
                0.0,
                Some(w),
                "the fingers branch from the forearm: no wrist joint".into(),
            );
            finger_root = e;
        }
        let u = hyps[best].joints[0];
        let iu = path.iter().position(|&x| x == u).unwrap_or(0);
        if iu > 0 {
            let zero = |x: usize| self.s.parent(x).is_some_and(|p| self.p[x].distance(self.p[p]) < 0.003 * self.h);
            let clav = path[..iu].iter().copied().find(|&x| !self.helper(x) && !zero(x)).unwrap_or(path[0]);
            let named = self.name_agrees(clav, Part::Shoulder);
            let candidates = path[..iu].iter().filter(|&&x| !self.helper(x) && !zero(x)).count();
            let base = if candidates > 1 { 0.45 } else { 0.8 };
            let conf = adjust(base, named) * side_conf;
            self.set(
                &format!("{prefix}Shoulder"),
                Some(clav),
                conf,
                Some(u),
                format!("clavicle between the chest and the upper arm{}", suffix(named)),
            );
        }
        Some(finger_root)
    }

    /// Fingers: chains from the hand; the thumb is the chain set apart; the others ordered
    /// across the hand from the thumb (index, middle, ring, little).
    fn map_fingers(&mut self, side: Side, hand: usize) {
        let prefix = if side == Side::Left { "left" } else { "right" };
        // Finger chains; a shared metacarpal joint with several finger children is skipped.
        let mut chains: Vec<Vec<usize>> = Vec::new();
        for &c in &self.children[hand] {
            if self.helper(c) && self.children[c].is_empty() {
                continue;
            }
            let real: Vec<usize> = self.children[c]
                .iter()
                .copied()
                .filter(|&g| !self.children[g].is_empty() || self.tip[g].is_some() || !self.helper(g))
                .collect();
            if real.len() >= 2 && !self.names[c].says(Part::Thumb) {
                for g in real {
                    chains.push(self.main_path(g));
                }
            } else {
                chains.push(self.main_path(c));
            }
        }
        // Drop trailing end markers and zero-length joints at the tip.
        for ch in &mut chains {
            while ch.len() > 1 {
                let Some(&last) = ch.last() else { break };
                let prev = ch[ch.len() - 2];
                let short = self.p[last].distance(self.p[prev]) < 0.002 * self.h;
                if self.helper(last)
                    && !self.names[last]
                        .parts
                        .iter()
                        .any(|p| matches!(p, Part::Thumb | Part::Index | Part::Middle | Part::Ring | Part::Little))
                    || short
                {
                    ch.pop();
                } else {
                    break;
                }
            }
        }
        // Joints at the wrist itself (zero-length helpers) and helper joints leading a chain are
        // not finger joints.
        for ch in &mut chains {
            while ch.len() > 1 && (self.p[ch[0]].distance(self.p[hand]) < 0.004 * self.h || self.helper(ch[0])) {
                ch.remove(0);
            }
        }
        chains.retain(|c| !c.is_empty());
        if chains.is_empty() {
            return;
        }
        // Metacarpals: chains whose first joints coincide (they all start at the wrist) begin
        // with a metacarpal; the finger proper starts after it.
        let starts: Vec<Vec3> = chains.iter().map(|c| self.p[c[0]]).collect();
        for (i, ch) in chains.iter_mut().enumerate() {
            let shared = starts.iter().enumerate().any(|(k, s)| k != i && s.distance(starts[i]) < 0.01 * self.h);
            if shared && ch.len() >= 2 && self.p[ch[0]].distance(self.p[hand]) > 0.01 * self.h {
                ch.remove(0);
            }
        }
        // Where each finger lies: the mean of its joints (knuckles alone cluster when the chains
        // start with metacarpals at the wrist).
        let knuckles: Vec<Vec3> =
            chains.iter().map(|ch| ch.iter().map(|&j| self.p[j]).sum::<Vec3>() / ch.len() as f32).collect();
        let knuckle = |k: usize| knuckles[k];
        let named_thumb = chains.iter().position(|ch| ch.iter().take(2).any(|&j| self.names[j].says(Part::Thumb)));
        let thumb = named_thumb.or_else(|| {
            if chains.len() < 2 {
                return None;
            }
            // The chain farthest from the others (roots and directions).
            (0..chains.len()).max_by(|&a, &b| {
                let iso = |i: usize| -> f32 {
                    let others: Vec<Vec3> = (0..chains.len()).filter(|&k| k != i).map(&knuckle).collect();
                    let mean = others.iter().copied().sum::<Vec3>() / others.len().max(1) as f32;
                    let dir_i = (self.p[*chains[i].last().unwrap_or(&chains[i][0])] - self.p[hand]).normalize_or_zero();
                    let dir_o: Vec3 = (0..chains.len())
                        .filter(|&k| k != i)
                        .map(|k| {
                            (self.p[*chains[k].last().unwrap_or(&chains[k][0])] - self.p[hand]).normalize_or_zero()
                        })
                        .sum::<Vec3>()
                        .normalize_or_zero();
                    knuckle(i).distance(mean) / self.h * 20.0 + (1.0 - dir_i.dot(dir_o))
                };
                iso(a).total_cmp(&iso(b))
            })
        });
        let thumb_conf = if named_thumb.is_some() {
            0.9
        } else if chains.len() >= 4 {
            0.7
        } else {
            0.45
        };
        if let Some(t) = thumb {
            let ch = chains[t].clone();
            let roles = ["ThumbMetacarpal", "ThumbProximal", "ThumbDistal"];
            for (i, &j) in ch.iter().take(3).enumerate() {
                self.set(
                    &format!("{prefix}{}", roles[i]),
                    Some(j),
                    thumb_conf,
                    ch.get(i + 1).copied(),
                    format!("thumb: the finger chain set apart from the others, joint {}", i + 1),
                );
            }
        }
        let mut others: Vec<usize> = (0..chains.len()).filter(|&k| Some(k) != thumb).collect();
        // One chain besides the thumb is a mitten or a finger proxy: which finger it is, nobody
        // can say.
        if others.len() < 2 {
            return;
        }
        // Order across the hand from the thumb side.
        let from = thumb.map_or_else(|| knuckle(others[0]), &knuckle);
        others.sort_by(|&a, &b| knuckle(a).distance(from).total_cmp(&knuckle(b).distance(from)));
        let finger_names: Vec<Option<Part>> = others
            .iter()
            .map(|&k| {
                chains[k].iter().take(2).find_map(|&j| {
                    self.names[j]
                        .parts
                        .iter()
                        .copied()
                        .find(|p| matches!(p, Part::Index | Part::Middle | Part::Ring | Part::Little))
                })
            })
            .collect();
        let order = [("Index", Part::Index), ("Middle", Part::Middle), ("Ring", Part::Ring), ("Little", Part::Little)];
        let slots: Vec<usize> = match others.len() {
            1 => vec![0],
            2 => vec![0, 3],
            3 => vec![0, 1, 3],
            _ => vec![0, 1, 2, 3],
        };
        let geometric_conf = if others.len() == 4 { 0.75 } else { 0.4 };
        for (rank, &k) in others.iter().enumerate().take(4) {
            // Names pick the finger where they say one; else the order across the hand.
            let slot = match finger_names[rank] {
                Some(p) => order.iter().position(|(_, q)| *q == p).unwrap_or(slots[rank.min(slots.len() - 1)]),
                None => slots[rank.min(slots.len() - 1)],
            };
            let conf = if finger_names[rank].is_some() { 0.9 } else { geometric_conf };
            let mut ch = chains[k].clone();
            // A metacarpal starts at the wrist, well before the knuckle.
            if ch.len() >= 4 {
                let d0 = self.p[ch[0]].distance(self.p[hand]);
                let d1 = self.p[ch[1]].distance(self.p[hand]);
                if d0 < 0.45 * d1 {
                    ch.remove(0);
                }
            }
            let roles = ["Proximal", "Intermediate", "Distal"];
            let finger = order[slot].0;
            for (i, &j) in ch.iter().take(3).enumerate() {
                self.set(
                    &format!("{prefix}{finger}{}", roles[i]),
                    Some(j),
                    conf,
                    ch.get(i + 1).copied(),
                    format!("{} finger from the thumb across the hand, joint {}", rank + 1, i + 1),
                );
            }
        }
    }

    /// Eyes and jaw: only where names say so, under the head.
    fn map_face(&mut self, head: usize) {
        let mut found: Vec<(&'static str, usize, &'static str)> = Vec::new();
        for c in self.subtree(head).skip(1) {
            let n = &self.names[c];
            let near_head = self.s.parent(c).is_some_and(|p| p == head || self.s.parent(p) == Some(head));
            if n.says(Part::Eye) && !n.is_helper() && near_head {
                let side = n.side.or_else(|| {
                    let d = (self.p[c] - self.p[head]).dot(self.lateral);
                    if d.abs() < 1e-6 {
                        None
                    } else if self.guesses_side_sign() * d > 0.0 {
                        Some(Side::Left)
                    } else {
                        Some(Side::Right)
                    }
                });
                match side {
                    Some(Side::Left) => found.push(("leftEye", c, "named eye, under the head")),
                    Some(Side::Right) => found.push(("rightEye", c, "named eye, under the head")),
                    _ => {}
                }
            }
            if n.says(Part::Jaw) && !n.is_helper() && self.s.parent(c) == Some(head) {
                found.push(("jaw", c, "named jaw, under the head"));
            }
        }
        for (name, c, why) in found {
            if bone(name).and_then(|b| self.guesses[b].joint).is_none() {
                self.set(name, Some(c), 0.8, None, why.into());
            }
        }
    }

    /// +1 when the lateral axis points to the character's left (from the mapped upper legs).
    fn guesses_side_sign(&self) -> f32 {
        let l = bone("leftUpperLeg").and_then(|b| self.guesses[b].joint);
        let r = bone("rightUpperLeg").and_then(|b| self.guesses[b].joint);
        match (l, r) {
            (Some(l), Some(r)) => (self.p[l] - self.p[r]).dot(self.lateral).signum(),
            _ => 1.0,
        }
    }
}

/// Cost of a bone-length ratio against its typical value: steep near it (it separates twist
/// joints and clavicles from limb joints), flatter far from it (cartoon proportions are real).
fn ratio_cost(ratio: f32, ideal: f32) -> f32 {
    let x = (ratio / ideal).ln().abs();
    if x <= 0.4 { 2.0 * x } else { 0.8 + 0.5 * (x - 0.4) }
}

/// For two mirror-image limb chains of the same length, makes both choose the same positions
/// along their chains (thigh, knee, ankle at the same steps): the pattern with the lowest summed
/// cost of the two sides. A rig whose left and right differ slightly in geometry then does not
/// map its ankle one joint lower on one side.
fn symmetric_choice(a: &mut Pick, b: &mut Pick) {
    if a.path.len() != b.path.len() {
        return;
    }
    let pattern = |p: &Pick, h: &Hyp| -> Option<Vec<usize>> {
        h.joints.iter().map(|j| p.path.iter().position(|x| x == j)).collect()
    };
    let mut best: Option<(f32, usize, usize)> = None;
    for (i, ha) in a.hyps.iter().enumerate() {
        let Some(pa) = pattern(a, ha) else { continue };
        for (k, hb) in b.hyps.iter().enumerate() {
            if pattern(b, hb).as_ref() == Some(&pa) {
                let c = ha.cost + hb.cost;
                if best.is_none_or(|(bc, ..)| c < bc) {
                    best = Some((c, i, k));
                }
            }
        }
    }
    if let Some((_, i, k)) = best {
        a.best = i;
        b.best = k;
    }
}

fn best_of(h: &[Hyp]) -> Option<usize> {
    (0..h.len()).min_by(|&a, &b| h[a].cost.total_cmp(&h[b].cost))
}

/// Confidence of slot `i` of the best hypothesis: margin to the best hypothesis that puts a
/// different joint in that slot. Also returns that joint (the runner-up).
fn confidence(h: &[Hyp], best: usize, i: usize) -> (f32, Option<usize>) {
    let chosen = h[best].joints[i];
    let alt = h.iter().filter(|x| x.joints[i] != chosen).min_by(|a, b| a.cost.total_cmp(&b.cost));
    match alt {
        Some(a) => {
            let margin = (a.cost - h[best].cost).max(0.0);
            (1.0 - (-margin / 0.35).exp(), Some(a.joints[i]))
        }
        None => (0.95, None),
    }
}

fn adjust(conf: f32, named: Option<bool>) -> f32 {
    match named {
        Some(true) => (conf * 0.5 + 0.5).max(conf),
        Some(false) => conf * 0.7,
        None => conf,
    }
}

fn suffix(named: Option<bool>) -> &'static str {
    match named {
        Some(true) => "; name agrees",
        Some(false) => "; name disagrees",
        None => "",
    }
}
