//! The scoring shared by the limb steps (Algorithm 3): hypotheses and their costs, the name
//! evidence, bone-length ratios, confidences from cost margins, and setting a limb chain's three
//! bones from its chosen hypothesis.

use super::Mapper;
use crate::mapping::names::Part;

/// A candidate assignment with its cost (lower is better).
#[derive(Clone, Debug)]
pub(super) struct Hyp {
    /// The joints, one per slot (upper, middle, end).
    pub(super) joints: Vec<usize>,
    /// Lower is better.
    pub(super) cost: f32,
}

/// The scored hypotheses for one limb chain.
#[derive(Clone, Debug)]
pub(super) struct Pick {
    /// The chain the hypotheses are drawn from.
    pub(super) path: Vec<usize>,
    /// Every hypothesis scored.
    pub(super) hyps: Vec<Hyp>,
    /// Index of the chosen one in `hyps`.
    pub(super) best: usize,
}

impl Pick {
    /// The joint in slot `i` of the chosen hypothesis.
    pub(super) fn joint(&self, i: usize) -> usize {
        self.hyps[self.best].joints[i]
    }
}

impl Mapper<'_> {
    /// Name evidence for `j` being `part`: negative supports, positive contradicts.
    pub(super) fn name_cost(&self, j: usize, part: Part, rivals: &[Part]) -> f32 {
        let n = &self.names[j];
        let mut c = 0.0;
        let says = |p: Part| {
            n.says(p)
                || (p == Part::UpperLeg && n.says(Part::Hips) && n.side.is_some())
                || (p == Part::Hand && n.says(Part::Hand))
        };
        // A finger's name ("MiddleHand", "LeftHandIndex1") does not support the hand itself.
        let finger =
            n.parts.iter().any(|p| matches!(p, Part::Thumb | Part::Index | Part::Middle | Part::Ring | Part::Little));
        if part == Part::Hand && finger {
            c += 0.35;
        } else if says(part) {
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

    /// Whether the name of `j` says `part`; `None` when it says no part at all.
    pub(super) fn name_agrees(&self, j: usize, part: Part) -> Option<bool> {
        let n = &self.names[j];
        if n.parts.is_empty() {
            return None;
        }
        let ok = n.says(part) || (part == Part::UpperLeg && n.says(Part::Hips) && n.side.is_some());
        Some(ok)
    }

    /// Sets the three bones of a limb chain (upper, lower, end) from the chosen hypothesis, each
    /// with its confidence against the runner-up, adjusted by whether the joint's name agrees.
    pub(super) fn assign_limb_chain(
        &mut self,
        prefix: &str,
        pick: &Pick,
        side_conf: f32,
        roles: [(&str, Part, &str); 3],
    ) {
        let (hyps, best) = (&pick.hyps, pick.best);
        for (i, (role, part, reason)) in roles.into_iter().enumerate() {
            let (conf, runner) = confidence(hyps, best, i);
            let j = hyps[best].joints[i];
            let named = self.name_agrees(j, part);
            let conf = adjust(conf, named) * side_conf;
            self.set(&format!("{prefix}{role}"), Some(j), conf, runner, format!("{reason}{}", suffix(named)));
        }
    }
}

/// Cost of a bone-length ratio against its typical value: steep near it (it separates twist
/// joints and clavicles from limb joints), flatter far from it (cartoon proportions are real).
pub(super) fn ratio_cost(ratio: f32, ideal: f32) -> f32 {
    let x = (ratio / ideal).ln().abs();
    if x <= 0.4 { 2.0 * x } else { 0.8 + 0.5 * (x - 0.4) }
}

impl Mapper<'_> {
    /// For two mirror-image limb chains, makes both choose the same places along their chains
    /// (thigh, knee, ankle at the same distances from the limb's root): the pair of hypotheses
    /// with the lowest summed cost among those whose joints are each other's nearest by distance
    /// along the chain. A rig whose left and right differ slightly (one more joint where the
    /// thumb branches, one side a little longer) then does not map its wrist or ankle one joint
    /// further on one side. Pose independent: distances are measured along the bones.
    pub(super) fn symmetric_choice(&self, a: &mut Pick, b: &mut Pick) {
        let arc = |p: &Pick| -> Vec<f32> {
            let from = p.path.first().map_or(glam::Vec3::ZERO, |&r| self.p[r]);
            self.profile(&p.path, from)
        };
        let (arc_a, arc_b) = (arc(a), arc(b));
        // The joint of `other` nearest along its chain to arc length `at`.
        let nearest = |path: &[usize], arcs: &[f32], at: f32| -> Option<usize> {
            (0..path.len()).min_by(|&x, &y| (arcs[x] - at).abs().total_cmp(&(arcs[y] - at).abs())).map(|i| path[i])
        };
        let arc_of = |path: &[usize], arcs: &[f32], j: usize| path.iter().position(|&x| x == j).map(|i| arcs[i]);
        let matches = |ha: &Hyp, hb: &Hyp| -> bool {
            ha.joints.iter().zip(&hb.joints).all(|(&ja, &jb)| {
                let (Some(sa), Some(sb)) = (arc_of(&a.path, &arc_a, ja), arc_of(&b.path, &arc_b, jb)) else {
                    return false;
                };
                nearest(&b.path, &arc_b, sa) == Some(jb) || nearest(&a.path, &arc_a, sb) == Some(ja)
            })
        };
        let mut best: Option<(f32, usize, usize)> = None;
        for (i, ha) in a.hyps.iter().enumerate() {
            for (k, hb) in b.hyps.iter().enumerate() {
                let c = ha.cost + hb.cost;
                if best.is_none_or(|(bc, ..)| c < bc) && matches(ha, hb) {
                    best = Some((c, i, k));
                }
            }
        }
        if let Some((_, i, k)) = best {
            a.best = i;
            b.best = k;
        }
    }
}

/// Index of the cheapest hypothesis.
pub(super) fn best_of(h: &[Hyp]) -> Option<usize> {
    (0..h.len()).min_by(|&a, &b| h[a].cost.total_cmp(&h[b].cost))
}

/// Confidence of slot `i` of the best hypothesis: margin to the best hypothesis that puts a
/// different joint in that slot. Also returns that joint (the runner-up).
pub(super) fn confidence(h: &[Hyp], best: usize, i: usize) -> (f32, Option<usize>) {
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

/// A confidence raised when the name agrees, lowered when it disagrees.
pub(super) fn adjust(conf: f32, named: Option<bool>) -> f32 {
    match named {
        Some(true) => (conf * 0.5 + 0.5).max(conf),
        Some(false) => conf * 0.7,
        None => conf,
    }
}

/// The reason's note on the name: agrees, disagrees or nothing.
pub(super) fn suffix(named: Option<bool>) -> &'static str {
    match named {
        Some(true) => "; name agrees",
        Some(false) => "; name disagrees",
        None => "",
    }
}
