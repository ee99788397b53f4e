//! Units and axes of an imported skeleton: detected, or set by the user.
//!
//! Imported data is never converted in place: a skeleton keeps the file's own numbers (so exports
//! write the original values back), and carries a [`CoordinateFrame`] that says how to read them.

use glam::Vec3;
use serde::Serialize;

/// A signed coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Axis {
    /// +X
    #[serde(rename = "+x")]
    PosX,
    /// -X
    #[serde(rename = "-x")]
    NegX,
    /// +Y
    #[serde(rename = "+y")]
    PosY,
    /// -Y
    #[serde(rename = "-y")]
    NegY,
    /// +Z
    #[serde(rename = "+z")]
    PosZ,
    /// -Z
    #[serde(rename = "-z")]
    NegZ,
}

impl Axis {
    /// Unit vector of this axis.
    #[must_use]
    pub fn vector(self) -> Vec3 {
        match self {
            Self::PosX => Vec3::X,
            Self::NegX => Vec3::NEG_X,
            Self::PosY => Vec3::Y,
            Self::NegY => Vec3::NEG_Y,
            Self::PosZ => Vec3::Z,
            Self::NegZ => Vec3::NEG_Z,
        }
    }

    /// Axis from a component index (0, 1, 2) and sign.
    #[must_use]
    pub fn from_index(i: usize, positive: bool) -> Self {
        match (i, positive) {
            (0, true) => Self::PosX,
            (0, false) => Self::NegX,
            (1, true) => Self::PosY,
            (1, false) => Self::NegY,
            (_, true) => Self::PosZ,
            (_, false) => Self::NegZ,
        }
    }

    /// Component index 0..3.
    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Self::PosX | Self::NegX => 0,
            Self::PosY | Self::NegY => 1,
            Self::PosZ | Self::NegZ => 2,
        }
    }

    /// Parses `x`, `+y`, `-z` (case-insensitive).
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        let s = s.trim().to_ascii_lowercase();
        let (neg, rest) = match s.strip_prefix('-') {
            Some(r) => (true, r),
            None => (false, s.strip_prefix('+').unwrap_or(&s)),
        };
        let i = match rest {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return None,
        };
        Some(Self::from_index(i, !neg))
    }

    /// `+x` style label.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::PosX => "+x",
            Self::NegX => "-x",
            Self::PosY => "+y",
            Self::NegY => "-y",
            Self::PosZ => "+z",
            Self::NegZ => "-z",
        }
    }
}

/// Where a value came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Provenance {
    /// Fixed by the format's specification (glTF: Y-up, metres).
    Spec,
    /// Guessed from the skeleton's geometry.
    Detected,
    /// Given by the user.
    User,
}

/// Known length units, with metres per unit.
pub const UNITS: &[(&str, f32)] = &[
    ("m", 1.0),
    ("dm", 0.1),
    ("cm", 0.01),
    ("mm", 0.001),
    ("in", 0.0254),
    ("ft", 0.3048),
    // CMU ASF files: `:units length 0.45` means one unit is 1/0.45 inch.
    ("asf", 0.0254 / 0.45),
];

/// Metres per unit for a unit name (`m`, `cm`, `inch`...).
#[must_use]
pub fn unit_scale(name: &str) -> Option<f32> {
    let n = name.trim().to_ascii_lowercase();
    let n = match n.as_str() {
        "inch" | "inches" => "in",
        "metre" | "meter" | "metres" | "meters" => "m",
        "centimetre" | "centimeter" | "centimetres" | "centimeters" => "cm",
        "millimetre" | "millimeter" | "millimetres" | "millimeters" => "mm",
        "decimetre" | "decimeter" | "decimetres" | "decimeters" => "dm",
        "feet" | "foot" => "ft",
        other => other,
    };
    UNITS.iter().find(|(u, _)| *u == n).map(|(_, s)| *s)
}

/// How to read an imported skeleton's numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CoordinateFrame {
    /// The character's up direction in file coordinates.
    pub up: Axis,
    /// Where `up` came from.
    pub up_source: Provenance,
    /// The direction the character faces in file coordinates.
    pub forward: Axis,
    /// Where `forward` came from.
    pub forward_source: Provenance,
    /// Metres per file unit.
    pub metres_per_unit: f32,
    /// Unit name from [`UNITS`], or `"unknown"`.
    pub unit: String,
    /// Where the unit came from.
    pub unit_source: Provenance,
    /// Height of the rest pose along `up`, in file units.
    pub height: f32,
}

/// Assumed height of an adult when no unit fits.
const TYPICAL_HEIGHT_M: f32 = 1.7;

/// Guesses up, forward and unit from one or more poses (model-space joint positions, joint 0 is
/// the root; `parents` gives the hierarchy). Each pose votes; the height is the median.
///
/// Up axis: of the two larger extents, the lateral one is mirror-symmetric about the root and the
/// up one is not (unless one extent clearly dominates, as with arms down). Up sign: toward the
/// upper body, which is the subtree with the most joints at the first branching joint. Forward:
/// the horizontal direction from low leaf joints (toes, foot tips) away from their parents.
#[must_use]
pub fn detect(poses: &[&[Vec3]], parents: &[Option<usize>]) -> CoordinateFrame {
    // Votes weighted by each pose's quality, so a meaningless pose (a zero-rotation rest built
    // from rotated local frames, or a broken frame) is outvoted by good ones.
    let mut up_votes = [0.0f32; 6];
    let mut fwd_votes = [0.0f32; 6];
    let mut heights = Vec::new();
    for pose in poses {
        if pose.is_empty() || pose.len() != parents.len() {
            continue;
        }
        let (up, fwd, h, q) = detect_one(pose, parents);
        let w = q * q + 1e-3;
        up_votes[axis_slot(up)] += w;
        fwd_votes[axis_slot(fwd)] += w;
        heights.push((q, h));
    }
    let best = |v: &[f32; 6]| (0..6).max_by(|&i, &j| v[i].total_cmp(&v[j]).then((i == 2).cmp(&(j == 2)))).unwrap_or(2);
    let up = slot_axis(best(&up_votes));
    // Forward must be perpendicular to up: drop votes along the up axis.
    for (i, v) in fwd_votes.iter_mut().enumerate() {
        if slot_axis(i).index() == up.index() {
            *v = 0.0;
        }
    }
    let forward = if fwd_votes.iter().all(|&v| v == 0.0) {
        Axis::from_index(if up.index() == 2 { 1 } else { 2 }, true)
    } else {
        slot_axis(best(&fwd_votes))
    };
    // Height of the best-quality pose.
    let height = heights.iter().max_by(|a, b| a.0.total_cmp(&b.0)).map_or(0.0, |x| x.1);
    let (unit, metres_per_unit) = guess_unit(height);
    CoordinateFrame {
        up,
        up_source: Provenance::Detected,
        forward,
        forward_source: Provenance::Detected,
        metres_per_unit,
        unit: unit.to_string(),
        unit_source: Provenance::Detected,
        height,
    }
}

/// The up axis a single pose suggests and how much the pose looks like a standing body along it
/// (0..1: upper body and legs separate cleanly). Used to pick a representative pose when the rest pose is meaningless.
#[must_use]
pub fn pose_quality(positions: &[Vec3], parents: &[Option<usize>]) -> (Axis, f32) {
    if positions.is_empty() || positions.len() != parents.len() {
        return (Axis::PosY, 0.0);
    }
    let (up, _, _, q) = detect_one(positions, parents);
    (up, q)
}

fn axis_slot(a: Axis) -> usize {
    a.index() * 2 + usize::from(matches!(a, Axis::NegX | Axis::NegY | Axis::NegZ))
}

fn slot_axis(i: usize) -> Axis {
    Axis::from_index(i / 2, i.is_multiple_of(2))
}

/// Detects (up, forward, height, quality) for one pose. Quality is how cleanly the upper body and
/// the legs separate along the chosen up axis (about 1 for a standing pose).
fn detect_one(p: &[Vec3], parents: &[Option<usize>]) -> (Axis, Axis, f32, f32) {
    let body = Branches::of(parents, p.len());
    let origin = p[body.branch];
    let (extent, asym) = spread(p, &body.members, origin);
    let upper = body.children[body.branch].iter().copied().max_by_key(|&c| body.size[c]);
    let (leg_far, far_upper) = far_points(p, &body, origin, upper);
    let (up_i, sign, quality) = choose_up(&leg_far, far_upper, origin, extent, asym);
    let height = extent[up_i];
    let up = Axis::from_index(up_i, sign >= 0.0);
    let forward = forward_axis(p, parents, &body, up_i, up, height);
    (up, forward, height, quality)
}

/// The hierarchy seen from its branching joint (the hips for a humanoid).
struct Branches {
    /// Children of each joint (only those listed after their parent).
    children: Vec<Vec<usize>>,
    /// Joints in each joint's subtree, itself included.
    size: Vec<usize>,
    /// The first joint with two or more children (the root for a single chain).
    branch: usize,
    /// The child of `branch` whose subtree each joint is in (`usize::MAX`: none).
    owner: Vec<usize>,
    /// `branch` and every joint below it.
    members: Vec<usize>,
}

impl Branches {
    /// The branches of `n` joints with the given parents (parents precede children).
    fn of(parents: &[Option<usize>], n: usize) -> Self {
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (j, par) in parents.iter().enumerate() {
            if let Some(par) = par
                && *par < j
            {
                children[*par].push(j);
            }
        }
        let mut size = vec![1usize; n];
        for j in (1..n).rev() {
            if let Some(par) = parents[j]
                && par < j
            {
                size[par] += size[j];
            }
        }
        // The branching joint (hips for a humanoid): the first joint with two or more children.
        let mut branch = 0;
        while children[branch].len() == 1 {
            branch = children[branch][0];
        }
        if children[branch].is_empty() {
            // A single chain: no branching joint, measure from the root.
            branch = 0;
        }
        // Which child subtree of the branch every joint belongs to (parents precede children).
        let mut owner = vec![usize::MAX; n];
        for &c in &children[branch] {
            owner[c] = c;
        }
        for j in branch + 1..n {
            if owner[j] == usize::MAX
                && let Some(q) = parents[j]
                && q < j
            {
                owner[j] = owner[q];
            }
        }
        let members: Vec<usize> = (0..n).filter(|&j| j == branch || owner[j] != usize::MAX).collect();
        Self { children, size, branch, owner, members }
    }
}

/// The members' extent along each axis, and how far from mirror-symmetric about `origin` they
/// lie along each (relative to the extent).
fn spread(p: &[Vec3], members: &[usize], origin: Vec3) -> (Vec3, [f32; 3]) {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &j in members {
        lo = lo.min(p[j]);
        hi = hi.max(p[j]);
    }
    let extent = (hi - lo).max(Vec3::ZERO);
    let m = members.len();
    let mut asym = [0.0f32; 3];
    for (a, slot) in asym.iter_mut().enumerate() {
        let mut v: Vec<f32> = members.iter().map(|&j| p[j][a] - origin[a]).collect();
        v.sort_by(f32::total_cmp);
        let s: f32 = (0..m).map(|i| (v[i] + v[m - 1 - i]).abs()).sum::<f32>() / m.max(1) as f32;
        *slot = s / extent[a].max(1e-9);
    }
    (extent, asym)
}

/// The far end of each leg (the branch's subtrees other than `upper`), as (distance from
/// `origin`, position), and the farthest point of the upper body, as (distance, offset).
fn far_points(p: &[Vec3], body: &Branches, origin: Vec3, upper: Option<usize>) -> (Vec<(f32, Vec3)>, (f32, Vec3)) {
    let at_branch = &body.children[body.branch];
    // The legs: the other subtrees at the branching joint. From their far ends (the feet) to
    // the branching joint (the hips) points up in nearly every pose (standing, walking, T, A).
    let mut leg_far: Vec<(f32, Vec3)> = Vec::new();
    for &c in at_branch {
        if Some(c) != upper {
            leg_far.push((0.0, origin));
        }
    }
    let leg_slot = |c: usize| at_branch.iter().filter(|&&x| Some(x) != upper).position(|&x| x == c);
    let mut far_upper = (0.0f32, Vec3::ZERO);
    for &j in &body.members {
        if j == body.branch {
            continue;
        }
        let d = p[j] - origin;
        if Some(body.owner[j]) == upper {
            if d.length() > far_upper.0 {
                far_upper = (d.length(), d);
            }
        } else if let Some(k) = leg_slot(body.owner[j])
            && d.length() > leg_far[k].0
        {
            leg_far[k] = (d.length(), p[j]);
        }
    }
    (leg_far, far_upper)
}

/// The up axis (index, sign, quality): from the feet to the hips where the legs tell; else, of
/// the two larger extents, the less mirror-symmetric one.
fn choose_up(
    leg_far: &[(f32, Vec3)],
    far_upper: (f32, Vec3),
    origin: Vec3,
    extent: Vec3,
    asym: [f32; 3],
) -> (usize, f32, f32) {
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| extent[a].total_cmp(&extent[b]));
    let (a, b) = (axes[1], axes[2]);
    let reach: f32 = leg_far.iter().map(|l| l.0).sum::<f32>() / leg_far.len().max(1) as f32;
    let feet = leg_far.iter().map(|l| l.1).sum::<Vec3>() / leg_far.len().max(1) as f32;
    let v = origin - feet;
    if !leg_far.is_empty() && reach > 0.0 && v.length() > 0.3 * reach {
        let i = (0..3).max_by(|&x, &y| v[x].abs().total_cmp(&v[y].abs())).unwrap_or(1);
        // Quality: legs long, parallel and along one axis; the upper body on the other side.
        let along = v[i].abs() / v.length();
        let upper_side = if far_upper.0 > 0.0 { (far_upper.1[i] * v[i].signum() / far_upper.0).max(0.0) } else { 0.0 };
        (i, v[i], (v.length() / reach).min(1.0) * along * (0.5 + 0.5 * upper_side))
    } else {
        // No legs to go by: of the two larger extents, the less mirror-symmetric one.
        let i = if asym[b] >= asym[a] || extent[b] > 1.35 * extent[a] { b } else { a };
        let s = far_upper.1[i];
        (i, s, 0.2 * (s.abs() / extent[i].max(1e-9)).min(1.0))
    }
}

/// Forward: the horizontal direction from low leaf joints (toes, foot tips) away from their
/// parents; the larger horizontal component wins.
fn forward_axis(p: &[Vec3], parents: &[Option<usize>], body: &Branches, up_i: usize, up: Axis, height: f32) -> Axis {
    let upv = up.vector();
    let lowest = body.members.iter().map(|&j| p[j].dot(upv)).fold(f32::INFINITY, f32::min);
    let mut fwd = Vec3::ZERO;
    for &j in &body.members {
        if !body.children[j].is_empty() {
            continue;
        }
        let Some(par) = parents[j] else { continue };
        if p[j].dot(upv) - lowest > height * 0.2 {
            continue;
        }
        let d = p[j] - p[par];
        fwd += d - upv * d.dot(upv);
    }
    let mut best = if up_i == 2 { 1 } else { 2 };
    for i in 0..3 {
        if i != up_i && fwd[i].abs() > fwd[best].abs() {
            best = i;
        }
    }
    Axis::from_index(best, fwd[best] >= 0.0)
}

/// The unit that makes `height` closest to an adult's height; `unknown` if none is within 2x.
#[must_use]
pub fn guess_unit(height: f32) -> (&'static str, f32) {
    if !(height.is_finite() && height > 0.0) {
        return ("unknown", 1.0);
    }
    let mut best = ("unknown", TYPICAL_HEIGHT_M / height, f32::INFINITY);
    for &(name, s) in UNITS {
        let err = (height * s / TYPICAL_HEIGHT_M).ln().abs();
        if err < best.2 {
            best = (name, s, err);
        }
    }
    if best.2 > 2f32.ln() { ("unknown", TYPICAL_HEIGHT_M / height) } else { (best.0, best.1) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_axes_and_units() {
        assert_eq!(Axis::parse("z"), Some(Axis::PosZ));
        assert_eq!(Axis::parse("-Y"), Some(Axis::NegY));
        assert_eq!(Axis::parse("w"), None);
        assert_eq!(unit_scale("cm"), Some(0.01));
        assert_eq!(unit_scale("inches"), Some(0.0254));
        assert_eq!(guess_unit(175.0).0, "cm");
        assert_eq!(guess_unit(1.8).0, "m");
        assert_eq!(guess_unit(68.0).0, "in");
    }
}
