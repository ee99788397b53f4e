//! Geometric measures on the mapped pose that every step uses: subtrees, reach, heights,
//! centroids, main paths, bone-length profiles and how mirror-symmetric two subtrees are.

use glam::Vec3;

use super::Mapper;

/// Height of `v` along `up`.
pub(super) fn up_of(v: Vec3, up: Vec3) -> f32 {
    v.dot(up)
}

impl Mapper<'_> {
    /// The joints of the subtree of `j` (`j` first).
    pub(super) fn subtree(&self, j: usize) -> std::ops::Range<usize> {
        j..self.end[j]
    }

    /// Positions of the joints and end sites of the subtree of `j`.
    pub(super) fn points_of(&self, j: usize) -> impl Iterator<Item = Vec3> + '_ {
        self.subtree(j).flat_map(move |k| std::iter::once(self.p[k]).chain(self.tip[k]))
    }

    /// Farthest distance from `from` over the subtree of `j` (joints and end sites).
    pub(super) fn reach(&self, j: usize, from: Vec3) -> f32 {
        self.points_of(j).map(|q| q.distance(from)).fold(0.0, f32::max)
    }

    /// Lowest height above the floor over the subtree of `j`.
    pub(super) fn lowest(&self, j: usize) -> f32 {
        self.points_of(j).map(|q| up_of(q, self.up) - self.floor).fold(f32::INFINITY, f32::min)
    }

    /// Highest height above the floor over the subtree of `j`.
    pub(super) fn highest(&self, j: usize) -> f32 {
        self.points_of(j).map(|q| up_of(q, self.up) - self.floor).fold(f32::NEG_INFINITY, f32::max)
    }

    /// Mean of the subtree's joints and end sites (the joint itself when there are none).
    pub(super) fn centroid(&self, j: usize) -> Vec3 {
        let (mut s, mut c) = (Vec3::ZERO, 0.0);
        for q in self.points_of(j) {
            s += q;
            c += 1.0;
        }
        if c > 0.0 { s / c } else { self.p[j] }
    }

    /// `v` without its component along up.
    pub(super) fn horizontal(&self, v: Vec3) -> Vec3 {
        v - self.up * v.dot(self.up)
    }

    /// Whether the name of `j` says it is a helper (twist, roll, end marker, ...).
    pub(super) fn helper(&self, j: usize) -> bool {
        self.names[j].is_helper()
    }

    /// Number of joints in the subtree of `j`.
    pub(super) fn size(&self, j: usize) -> usize {
        self.end[j] - j
    }

    /// Main path from `j`: follow the child with the largest subtree (ties: farther reach),
    /// preferring non-helper children; a helper that carries joints of its own (a twist joint
    /// mid-limb) counts as one.
    pub(super) fn main_path(&self, j: usize) -> Vec<usize> {
        let mut path = vec![j];
        let mut cur = j;
        while !self.children[cur].is_empty() {
            let from = self.p[cur];
            let next = self.children[cur].iter().copied().max_by(|&a, &b| {
                let carries = |c: usize| !self.helper(c) || !self.children[c].is_empty();
                let ka = (carries(a), self.size(a));
                let kb = (carries(b), self.size(b));
                ka.cmp(&kb).then(self.reach(a, from).total_cmp(&self.reach(b, from)))
            });
            let Some(nx) = next else { break };
            path.push(nx);
            cur = nx;
        }
        path
    }

    /// Distances from `from` to each joint of a path, cumulative along the bones.
    pub(super) fn profile(&self, path: &[usize], from: Vec3) -> Vec<f32> {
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
    pub(super) fn symmetry(&self, a: usize, b: usize, parent: usize) -> f32 {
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

    /// Distance of `j` from the sagittal plane.
    pub(super) fn lateral_dist(&self, j: usize) -> f32 {
        (self.p[j] - self.midpoint).dot(self.lateral).abs()
    }

    /// Distance of `x` from the segment `a`-`b`.
    pub(super) fn off_segment(&self, x: usize, a: usize, b: usize) -> f32 {
        let (pa, pb, px) = (self.p[a], self.p[b], self.p[x]);
        let d = pb - pa;
        let t = if d.length_squared() > 0.0 { ((px - pa).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
        px.distance(pa + d * t)
    }
}
