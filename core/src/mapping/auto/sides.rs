//! Left and right: the sagittal plane from the limb roots, which chain of each pair is the
//! left one (left = up × forward, forward from the toes, the motion, the knee and elbow bend or
//! the file's axes; names break ties), and the sign of the lateral axis once the legs are set.

use glam::Vec3;

use super::{Mapper, scoring::Pick};
use crate::mapping::profile::{Side, bone};

impl Mapper<'_> {
    /// Sets the sagittal plane: through the hips, its normal from the leg roots (from the arm
    /// roots when the legs do not part sideways; from the one leg's or arm's side of the hips in
    /// a partial map).
    pub(super) fn set_sagittal_plane(&mut self, hips: usize, legs: &[usize], arms: &[usize]) {
        self.midpoint = self.p[hips];
        let parting = |roots: &[usize], me: &Self| match roots {
            [a, b] => me.horizontal(me.centroid(*a) - me.centroid(*b)),
            [a] => me.horizontal(me.centroid(*a) - me.p[hips]),
            _ => glam::Vec3::ZERO,
        };
        let (la, aa) = (parting(legs, self), parting(arms, self));
        let lat = if legs.len() == 2 && la.length() > 1e-6 {
            la.normalize()
        } else if arms.len() == 2 && aa.length() > 1e-6 {
            aa.normalize()
        } else {
            (la + aa).normalize_or(Vec3::X)
        };
        self.lateral = lat;
    }

    /// Left/right: left = up × forward. Forward from the toes (foot to the next joint or to
    /// the foot's end site), else from the motion (knees bend forward, elbows backward), else
    /// from the knee and elbow bend in this pose, else the file's axes; names break ties and
    /// are overruled (with a warning) when they contradict the geometry.
    /// Returns (legs swapped, arms swapped, confidence factor); "not swapped" means chain a is
    /// the left one.
    pub(super) fn sides(
        &mut self,
        legs: &[&Pick],
        arms: &[&Pick],
        leg_roots: &[usize],
        arm_roots: &[usize],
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
        // How far chain a lies to the left of chain b; a single chain's upper arm or thigh (off
        // the midline in any pose) from the joint it branches from (the chest or the hips).
        let lat_of = |roots: &[usize], picks: &[&Pick], me: &Self| {
            let v = match (roots, picks) {
                ([a, b], _) => me.centroid(*a) - me.centroid(*b),
                ([a], [pick]) => me.p[pick.joint(0)] - me.s.parent(*a).map_or(me.midpoint, |p| me.p[p]),
                _ => Vec3::ZERO,
            };
            me.horizontal(v).dot(left_axis) / me.h
        };
        let geo_leg = lat_of(leg_roots, legs, self);
        let geo_arm = lat_of(arm_roots, arms, self);
        // Names: +1 when chain a is named left (or b right).
        let name_vote = |roots: &[usize], me: &Self| -> f32 {
            match (roots.first().and_then(|&a| me.side_name(a)), roots.get(1).and_then(|&b| me.side_name(b))) {
                (Some(Side::Left), _) | (_, Some(Side::Right)) => 1.0,
                (Some(Side::Right), _) | (_, Some(Side::Left)) => -1.0,
                _ => 0.0,
            }
        };
        let nl = name_vote(leg_roots, self);
        let na = name_vote(arm_roots, self);
        let geo_ok = left_axis != Vec3::ZERO && strength > 0.0;
        // The file's axes (its format's convention) count as geometry, unless the figure does
        // not stand along them (turned in its file): then it faces wherever it was turned, and
        // the names decide.
        let body_evidence = strength > 0.5 || (strength > 0.0 && self.axes_trusted);
        let decide = |geo: f32, name: f32| -> (bool, f32) {
            if geo_ok && geo.abs() > 0.01 && (body_evidence || name == 0.0) {
                let agree = name == 0.0 || (name > 0.0) == (geo > 0.0);
                (geo > 0.0, if agree { strength.max(if name != 0.0 { 0.95 } else { 0.0 }) } else { strength * 0.8 })
            } else if name != 0.0 {
                // Only the names say which side is which: right in practice, but doubtful.
                (name > 0.0, 0.45)
            } else {
                (true, 0.3)
            }
        };
        let (leg_a_left, leg_conf) = decide(geo_leg, nl);
        let (arm_a_left, arm_conf) = decide(geo_arm, na);
        for (what, geo, name, a_left) in [("legs", geo_leg, nl, leg_a_left), ("arms", geo_arm, na, arm_a_left)] {
            if geo_ok && body_evidence && geo.abs() > 0.01 && name != 0.0 && (name > 0.0) != a_left {
                self.warnings.push(format!(
                    "the names of the {what} say left and right the other way round than the geometry (forward from {source}); the geometry is followed"
                ));
            }
        }
        let conf = match (leg_roots.is_empty(), arm_roots.is_empty()) {
            (false, false) => leg_conf.min(arm_conf),
            (false, true) => leg_conf,
            _ => arm_conf,
        };
        (!leg_a_left, !arm_a_left, conf)
    }

    /// The side named anywhere along a subtree's main path (first that says one).
    fn side_name(&self, j: usize) -> Option<Side> {
        self.main_path(j).iter().take(4).find_map(|&k| self.names[k].side)
    }

    /// +1 when the lateral axis points to the character's left (from the mapped upper legs).
    pub(super) fn guesses_side_sign(&self) -> f32 {
        let l = bone("leftUpperLeg").and_then(|b| self.guesses[b].joint);
        let r = bone("rightUpperLeg").and_then(|b| self.guesses[b].joint);
        match (l, r) {
            (Some(l), Some(r)) => (self.p[l] - self.p[r]).dot(self.lateral).signum(),
            _ => 1.0,
        }
    }
}
