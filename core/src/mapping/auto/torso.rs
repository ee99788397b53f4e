//! The torso (Algorithm 1 and the head chain): the hips as the parent of the two
//! mirror-symmetric legs that reach the floor, the upper body above them, the neck chain that
//! rises highest from the chest, and the hips, spine, chest, neck and head bones.

use super::{
    Mapper,
    geometry::up_of,
    scoring::{adjust, suffix},
};
use crate::mapping::names::Part;

/// What [`Mapper::find_hips`] found.
#[derive(Clone, Debug)]
pub(super) struct Hips {
    /// The hips joint.
    pub(super) joint: usize,
    /// The hips child that carries the upper body.
    pub(super) upper: usize,
    /// The roots of the leg chains: two, or one in a partial map (a leg missing).
    pub(super) legs: Vec<usize>,
    /// How mirror-symmetric the legs are, 0..1.
    pub(super) leg_q: f32,
    /// The spine joint the legs hang from, when a Biped pelvis above it became the hips.
    pub(super) runner: Option<usize>,
    /// A note for the reason (the Biped pelvis), or empty.
    pub(super) note: &'static str,
}

impl Mapper<'_> {
    /// The hips: the parent of the legs ([`Self::find_legs`]), climbed to the nearest ancestor
    /// that also carries the upper body, and moved up to a Biped pelvis. `None` (the skeleton
    /// marked not humanoid) without legs or without a spine above them.
    pub(super) fn find_hips(&mut self) -> Option<Hips> {
        let (hips, legs, leg_q) = self.find_legs()?;
        // When the legs hang from a joint that carries nothing else (a pelvis helper beside the
        // spine), the hips is the nearest ancestor that also carries the upper body.
        let mut hips = hips;
        let mut upper = self.upper_body(hips, legs[0], legs[legs.len() - 1]);
        while upper.is_none() {
            let Some(par) = self.s.parent(hips) else { break };
            let from_child = hips;
            hips = par;
            upper = self.upper_body(hips, from_child, from_child);
        }
        let Some(upper) = upper else {
            self.not_humanoid(format!("no spine above the legs at {:?}", self.s.name(hips)));
            return None;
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
        Some(Hips { joint: hips, upper, legs, leg_q, runner: hips_runner, note: hips_note })
    }

    /// Sets the hips bone.
    pub(super) fn assign_hips(&mut self, found: &Hips) {
        let Hips { joint: hips, upper, leg_q, runner: hips_runner, note: hips_note, .. } = *found;
        let hips_name = if self.names[hips].says(Part::Hips) { "; name agrees" } else { "" };
        let why = if found.legs.len() == 2 {
            format!("parent of the two mirror-symmetric leg chains (symmetry {leg_q:.2})")
        } else {
            "parent of the only leg chain and the spine".to_string()
        };
        self.set(
            "hips",
            Some(hips),
            0.55 + 0.4 * leg_q + if hips_name.is_empty() { 0.0 } else { 0.05 },
            hips_runner.or(self.s.parent(hips)).or(Some(upper)),
            format!("{why}{hips_name}{hips_note}"),
        );
    }

    /// Height of `j` above the floor as a leg root sees it: a hips bone whose head sits at the
    /// floor (its tail at the pelvis, where the legs start) is measured from where its children
    /// start. `None` below 15 % of the height.
    fn above_floor(&self, j: usize) -> Option<f32> {
        // Measured against the joint's own height above the floor, not the whole figure's, so
        // short-legged characters with big heads still have legs.
        let mut above = up_of(self.p[j], self.up) - self.floor;
        if above < 0.15 * self.h {
            let starts = self.children[j].iter().map(|&c| up_of(self.p[c], self.up) - self.floor);
            above = starts.fold(f32::INFINITY, f32::min);
        }
        (above.is_finite() && above >= 0.15 * self.h).then_some(above)
    }

    /// Algorithm 1: the joint with two mirror-symmetric children that reach the floor. In a
    /// partial map, without such a pair, the joint with one child that reaches the floor and
    /// one that carries the upper body (a leg is missing).
    fn find_legs(&mut self) -> Option<(usize, Vec<usize>, f32)> {
        let n = self.s.len();
        let mut best: Option<(f32, usize, usize, usize)> = None;
        let mut most_legs = (0usize, 0usize);
        for j in 0..n {
            let from = self.p[j];
            let Some(above) = self.above_floor(j) else { continue };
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
        // Four or more floor-reaching limbs under one joint: a quadruped, crab or spider.
        if most_legs.0 >= 4 {
            self.not_humanoid(format!(
                "{} limbs reach the floor from {:?}: not a biped",
                most_legs.0,
                self.s.name(most_legs.1)
            ));
            self.partial = false;
            return None;
        }
        // A pair that a single chain elsewhere reaches far below is not the legs (arms hanging
        // beside a body that lost a leg): that chain is.
        let single = self.single_leg();
        let below_pair = |&(_, _, a, b): &(f32, usize, usize, usize)| {
            single.is_some_and(|(_, c)| self.lowest(c) < self.lowest(a).max(self.lowest(b)) - 0.15 * self.h)
        };
        match best.filter(|b| !below_pair(b)) {
            Some((_, hips, a, b)) => Some((hips, vec![a, b], self.symmetry(a, b, hips))),
            None => {
                self.not_humanoid("no pair of mirror-symmetric legs reaching the floor");
                let (hips, leg) = single.filter(|_| self.partial)?;
                self.missing.push("one leg (only one leg chain reaches the floor from the hips)".into());
                Some((hips, vec![leg], 0.0))
            }
        }
    }

    /// The joint with one child chain that reaches down towards the floor (the lowest of them)
    /// and another that carries the upper body (the most of it): the hips of a figure with one
    /// leg.
    fn single_leg(&self) -> Option<(usize, usize)> {
        let mut best: Option<(f32, usize, usize, usize)> = None;
        for j in 0..self.s.len() {
            let Some(above) = self.above_floor(j) else { continue };
            for &c in &self.children[j] {
                if self.reach(c, self.p[j]) < 0.45 * above || self.lowest(c) > 0.7 * above {
                    continue;
                }
                let Some(up) = self.upper_body(j, c, c) else { continue };
                let low = self.lowest(c);
                let better = best.is_none_or(|(bl, bs, _, _)| {
                    low < bl - 0.02 * self.h || (low <= bl + 0.02 * self.h && self.size(up) > bs)
                });
                if better {
                    best = Some((low, self.size(up), j, c));
                }
            }
        }
        best.map(|(_, _, j, c)| (j, c))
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

    /// The chain from the chest that rises highest (neck and head), excluding the arms.
    pub(super) fn head_chain(&self, chest: usize, arms: &[usize]) -> Option<Vec<usize>> {
        let top = self.children[chest]
            .iter()
            .copied()
            .filter(|c| !arms.contains(c))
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

    /// The head (by name, else by structure: where the neck chain branches or ends) and the neck
    /// below it, from the chain above the chest; sets both bones.
    pub(super) fn neck_and_head(&mut self, chest: usize, chain: &[usize]) -> (Option<usize>, Option<usize>) {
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
    pub(super) fn spine_chain(&mut self, hips: usize, top: Option<usize>) {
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
}
