//! The legs (Algorithm 3 for legs): each leg's (upper leg, knee, ankle) hypotheses along its
//! chain (with the foot of an IK-style rig parented elsewhere), and the leg and toe bones.

use super::{
    Mapper,
    geometry::up_of,
    scoring::{Hyp, Pick, adjust, best_of, ratio_cost, suffix},
};
use crate::mapping::{names::Part, profile::Side};

impl Mapper<'_> {
    /// Algorithm 3 for legs: (upper leg, knee, ankle) on the main path, then toes.
    pub(super) fn leg_pick(&self, root: usize) -> Option<Pick> {
        let mut path = self.main_path(root);
        // IK-style rigs: the leg chain stops at the ankle (an end marker there) and the foot is
        // parented elsewhere (to the root), starting where the shin ends. That joint is the foot.
        if let Some(foot) = self.detached_foot(root, &path) {
            if path
                .last()
                .is_some_and(|&l| self.children[l].is_empty() && self.p[l].distance(self.p[foot]) < 0.02 * self.h)
            {
                path.pop();
            }
            path.extend(self.main_path(foot));
        } else if let Some(&last) = path.last()
            && self.lowest(root) > 0.2 * self.h
        {
            // The leg chain stops above the floor: the joint near the floor right below the
            // chain's end is the foot.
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
                    // The joints skipped before the thigh are a hip or pelvis link: one that drops
                    // as far as a thigh would is the thigh itself (a short-legged character).
                    let drop = up_of(self.p[path[0]] - self.p[u], self.up);
                    c += 3.0 * (drop / thigh - 0.5).max(0.0);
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

    /// The foot of an IK-style leg whose chain ends in a leaf at the ankle: a joint outside the
    /// leg, not an ancestor of it, that starts where the chain ends and carries a bone of its own
    /// (the foot bone towards the toes).
    fn detached_foot(&self, root: usize, path: &[usize]) -> Option<usize> {
        let &last = path.last()?;
        // The leaf is the ankle's end marker: named so, or the third joint of a chain that has
        // no foot of its own (thigh, shin, end).
        let end_marker = self.helper(last) && !self.names[last].says(Part::Toes);
        if !self.children[last].is_empty() || path.len() < 3 || (path.len() > 3 && !end_marker) {
            return None;
        }
        let end = self.p[last];
        let leg = self.subtree(root);
        let near = 0.02 * self.h;
        (0..self.s.len())
            .filter(|&j| !leg.contains(&j) && !self.subtree(j).contains(&root))
            .filter(|&j| self.p[j].distance(end) < near)
            .filter(|&j| {
                self.children[j].iter().any(|&c| self.p[c].distance(self.p[j]) >= 0.02 * self.h)
                    || self.tip[j].is_some_and(|t| t.distance(self.p[j]) >= 0.02 * self.h)
            })
            .min_by(|&a, &b| self.p[a].distance(end).total_cmp(&self.p[b].distance(end)))
    }

    /// Sets the upper leg, lower leg, foot and toe bones of one side from its chosen hypothesis.
    pub(super) fn assign_leg(&mut self, side: Side, pick: &Pick, side_conf: f32) {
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
                // A leaf without an end site may be the foot's end marker: doubtful.
                let mut conf = adjust(if is_leaf && self.tip[t].is_none() { 0.45 } else { 0.8 }, named) * side_conf;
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
}
