//! Which source joint drives each target joint: the bones mapped on both sides (with missing
//! fingers following their neighbour), and the rule the per-frame pass follows for every target
//! joint (mapped, kept at rest, or a share of a chain between mapped joints).

use glam::Vec3;

use crate::{
    mapping::{HUMANOID, JointMap, bone},
    skeleton::{JointIndex, Skeleton},
};

/// What the per-frame pass does with one target joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum JointRule {
    /// Keep the aligned rest local rotation.
    Rest,
    /// Take the world rotation of this source joint's delta (index into `pairs`).
    Mapped(usize),
    /// An unmapped joint between mapped ones: a share of the rotation from the mapped ancestor
    /// to the mapped descendant `pair`; `k` of `n` joints in the chain. Inside a limb segment
    /// (twist joints of the upper arm, forearm, thigh, shin) only the twist about the segment's
    /// rest axis `twist_axis` (aligned rest, world) is shared, so the segment stays straight.
    Share { pair: usize, k: u16, n: u16, twist_axis: Option<Vec3> },
}

/// A finger's neighbours, nearest first: the finger a missing one follows.
const FINGER_NEIGHBOURS: [(&str, &[&str]); 4] = [
    ("Little", &["Ring", "Middle", "Index"]),
    ("Ring", &["Middle", "Little", "Index"]),
    ("Middle", &["Ring", "Index"]),
    ("Index", &["Middle", "Ring"]),
];

/// The source map with each finger bone that the target maps and the source does not (a
/// four-fingered cartoon hand onto a five-fingered one) set to the same segment of the nearest
/// finger the source has, so the target's extra finger curls with its neighbour instead of
/// staying straight. Thumbs move apart from the fingers and are never filled in.
pub(super) fn with_neighbour_fingers(source: &JointMap, target: &JointMap) -> JointMap {
    let mut out = source.clone();
    for side in ["left", "right"] {
        for (finger, neighbours) in FINGER_NEIGHBOURS {
            for segment in ["Proximal", "Intermediate", "Distal"] {
                let Some(b) = bone(&format!("{side}{finger}{segment}")) else { continue };
                if source.get(b).is_some() || target.get(b).is_none() {
                    continue;
                }
                let near =
                    neighbours.iter().find_map(|n| bone(&format!("{side}{n}{segment}")).and_then(|nb| source.get(nb)));
                if let Some(j) = near {
                    out.joints[b] = Some(j);
                }
            }
        }
    }
    out
}

/// The canonical bones mapped on both sides, by target joint.
pub(super) struct MappedBones {
    /// The source joint of each target joint's bone.
    pub(super) src_of_tgt: Vec<Option<JointIndex>>,
    /// The canonical bone of each target joint.
    pub(super) bone_of_tgt: Vec<Option<usize>>,
}

impl MappedBones {
    /// The bones `sm` and `tm` both map, for a target of `n` joints.
    pub(super) fn new(sm: &JointMap, tm: &JointMap, n: usize) -> Self {
        let mut src_of_tgt: Vec<Option<JointIndex>> = vec![None; n];
        let mut bone_of_tgt: Vec<Option<usize>> = vec![None; n];
        for b in 0..HUMANOID.len() {
            if let (Some(js), Some(jt)) = (sm.get(b), tm.get(b)) {
                src_of_tgt[jt] = Some(js);
                bone_of_tgt[jt] = Some(b);
            }
        }
        Self { src_of_tgt, bone_of_tgt }
    }
}

/// The pairs (source joint, target joint) of the bones mapped on both sides, in target joint
/// order, and the rule of every target joint: mapped joints take their pair, unmapped joints on
/// a single-child path from a mapped joint to a mapped descendant take a share of that chain
/// (twist only inside a limb segment, about its axis in `aligned_pos`, the aligned rest world
/// positions), the others keep the aligned rest.
pub(super) fn joint_rules(
    ts: &Skeleton,
    mapped: &MappedBones,
    aligned_pos: &[Vec3],
) -> (Vec<(JointIndex, JointIndex)>, Vec<JointRule>) {
    let n = ts.len();
    // Rules. Pairs are listed in target joint order.
    let mut pairs = Vec::new();
    let mut rules = vec![JointRule::Rest; n];
    let mut pair_of = vec![usize::MAX; n];
    for j in 0..n {
        if let Some(js) = mapped.src_of_tgt[j] {
            pair_of[j] = pairs.len();
            rules[j] = JointRule::Mapped(pairs.len());
            pairs.push((js, j));
        }
    }
    // Unmapped joints on a single-child path from a mapped joint to a mapped descendant.
    for j in 0..n {
        if !matches!(rules[j], JointRule::Mapped(_)) {
            continue;
        }
        for c in ts.children(j) {
            let mut chain = Vec::new();
            let mut cur = c;
            loop {
                if matches!(rules[cur], JointRule::Mapped(_)) {
                    break;
                }
                chain.push(cur);
                let kids: Vec<usize> = ts.children(cur).collect();
                // Follow the branch that leads to a mapped joint.
                let next = kids
                    .iter()
                    .copied()
                    .find(|&k| (k..n).take_while(|&x| is_desc(ts, x, k)).any(|x| pair_of[x] != usize::MAX));
                match next {
                    Some(nx) => cur = nx,
                    None => {
                        chain.clear();
                        break;
                    }
                }
            }
            if !chain.is_empty() && pair_of[cur] != usize::MAX {
                let len = chain.len() as u16 + 1;
                let limb = mapped.bone_of_tgt[j].is_some_and(|b| {
                    let name = HUMANOID[b].name;
                    ["UpperArm", "LowerArm", "UpperLeg", "LowerLeg"].iter().any(|l| name.ends_with(l))
                });
                let axis = (aligned_pos[cur] - aligned_pos[j]).normalize_or_zero();
                let twist_axis = (limb && axis != Vec3::ZERO).then_some(axis);
                for (k, &x) in chain.iter().enumerate() {
                    rules[x] = JointRule::Share { pair: pair_of[cur], k: k as u16 + 1, n: len, twist_axis };
                }
            }
        }
    }
    (pairs, rules)
}

/// Whether `x` is `of` or one of its descendants (parents come before their children).
fn is_desc(s: &Skeleton, x: usize, of: usize) -> bool {
    let mut cur = Some(x);
    while let Some(c) = cur {
        if c == of {
            return true;
        }
        if c < of {
            return false;
        }
        cur = s.parent(c);
    }
    false
}
