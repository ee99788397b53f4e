//! The arms (Algorithm 2, then Algorithm 3 for arms): the chest as the joint where the
//! mirror-symmetric pair of arm chains branches nearest the hips, each arm's (upper arm, elbow,
//! wrist) hypotheses along its chain, and the clavicle, arm and hand bones.

use super::{
    Mapper,
    geometry::up_of,
    scoring::{Hyp, Pick, adjust, best_of, ratio_cost, suffix},
};
use crate::mapping::{names::Part, profile::Side};

impl Mapper<'_> {
    /// Algorithm 2: the mirror-symmetric pair of long chains nearest the hips in the upper body,
    /// branching near the sagittal plane (set from the legs before).
    pub(super) fn find_arms(&self, upper: usize) -> Option<(usize, usize, usize, f32)> {
        let depths = self.s.depths();
        let mut best: Option<(usize, f32, usize, usize, usize, f32)> = None;
        for min_reach in [0.2, 0.12] {
            for j in self.subtree(upper) {
                let from = self.p[j];
                let kids: Vec<usize> =
                    self.children[j].iter().copied().filter(|&c| self.reach(c, from) >= min_reach * self.h).collect();
                // Arms branch from the body's midline (not two fingers of one hand).
                if kids.len() < 2 || self.lateral_dist(j) > 0.12 * self.h {
                    continue;
                }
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

    /// A partial map's single arm: the long chain of the upper body nearest the hips whose end
    /// lies farthest off the sagittal plane (the plane from the legs). Returns (chest, arm root).
    pub(super) fn single_arm(&self, upper: usize) -> Option<(usize, usize)> {
        let depths = self.s.depths();
        // The arm does not carry the head: the top of the upper body stays outside it.
        let top =
            self.subtree(upper).max_by(|&a, &b| up_of(self.p[a], self.up).total_cmp(&up_of(self.p[b], self.up)))?;
        let mut best: Option<((usize, f32), usize, usize)> = None;
        for j in self.subtree(upper) {
            for &c in &self.children[j] {
                if self.reach(c, self.p[j]) < 0.2 * self.h || self.subtree(c).contains(&top) {
                    continue;
                }
                let end = self.main_path(c).last().copied().unwrap_or(c);
                let off = self.lateral_dist(end);
                let key = (depths[j], -off);
                if off >= 0.03 * self.h && best.is_none_or(|b| key.0 < b.0.0 || (key.0 == b.0.0 && key.1 < b.0.1)) {
                    best = Some((key, j, c));
                }
            }
        }
        best.map(|(_, j, c)| (j, c))
    }

    /// Algorithm 3 for arms: (upper arm, elbow, wrist) on the main path; the clavicle before.
    /// Returns the hand.
    pub(super) fn arm_pick(&self, root: usize) -> Option<Pick> {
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
                    // The upper arm starts off the mid-line: fully doubtful within 4 % of the
                    // height of it, not at all beyond 7 %.
                    c += ((0.07 * self.h - self.lateral_dist(u)) / (0.03 * self.h)).clamp(0.0, 1.0);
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

    /// Sets the clavicle, upper arm, forearm and hand bones of one side from its chosen
    /// hypothesis. Returns the joint the fingers branch from (the hand, or the forearm when
    /// there is no wrist joint).
    pub(super) fn assign_arm(&mut self, side: Side, pick: &Pick, side_conf: f32) -> Option<usize> {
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
        // A joint named as the hand keeps the hand where the other fingers branch beside it
        // (a mitten palm with the thumb and index finger on the forearm).
        let named_hand = |j: usize| self.name_agrees(j, Part::Hand) == Some(true);
        let lone_hand = named_hand(w) && !self.children[e].iter().any(|&c| c != w && named_hand(c));
        if branches(e) >= 3 && branches(w) < 2 && lone_hand {
            finger_root = e;
        } else if branches(e) >= 3 && branches(w) < 2 {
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
}
