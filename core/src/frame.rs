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

/// Guesses up, forward and unit from model-space joint positions (`positions[0]` is the root;
/// `parents` gives the hierarchy; `tips` adds end-site positions as extra leaf points).
///
/// Up: of the three axes, the lateral one is mirror-symmetric about the root and the up one is
/// not; up is the larger remaining extent, its sign toward where most joints lie (the upper body
/// has more joints than the legs). Forward: the horizontal direction from leaf joints in the lower
/// third (feet) away from their parents (toes point forward), else +Z-like default.
#[must_use]
pub fn detect(positions: &[Vec3], parents: &[Option<usize>], tips: &[Vec3]) -> CoordinateFrame {
    let root = positions.first().copied().unwrap_or(Vec3::ZERO);
    let all: Vec<Vec3> = positions.iter().chain(tips).copied().collect();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in &all {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let extent = (hi - lo).max(Vec3::ZERO);
    // Asymmetry of each axis about the root: sorted offsets vs. sorted negated offsets.
    let mut asym = [0.0f32; 3];
    for (a, slot) in asym.iter_mut().enumerate() {
        let mut v: Vec<f32> = all.iter().map(|p| p[a] - root[a]).collect();
        v.sort_by(f32::total_cmp);
        let n = v.len();
        let s: f32 = (0..n).map(|i| (v[i] + v[n - 1 - i]).abs()).sum::<f32>() / n.max(1) as f32;
        *slot = s / extent[a].max(1e-6);
    }
    // Depth (forward) axis: smallest extent. Of the other two, up is the less symmetric, unless
    // one clearly dominates in extent (arms-down / A-pose).
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| extent[a].total_cmp(&extent[b]));
    let depth = axes[0];
    let (a, b) = (axes[1], axes[2]);
    let up_i = if extent[b] > 1.35 * extent[a] {
        b
    } else if asym[a] > asym[b] {
        a
    } else {
        b
    };
    let mean_up: f32 = positions.iter().map(|p| p[up_i] - root[up_i]).sum::<f32>();
    let up = Axis::from_index(up_i, mean_up >= 0.0);
    let upv = up.vector();
    let height = extent[up_i];

    // Forward: lower-third leaves pointing away from their parents, projected on the ground.
    let low = lo[up_i].min(hi[up_i]);
    let mut fwd = Vec3::ZERO;
    let has_child: Vec<bool> = {
        let mut h = vec![false; positions.len()];
        for p in parents.iter().flatten() {
            if let Some(x) = h.get_mut(*p) {
                *x = true;
            }
        }
        h
    };
    let lowest = positions.iter().map(|p| p.dot(upv)).fold(f32::INFINITY, f32::min);
    let _ = low;
    for (j, p) in positions.iter().enumerate() {
        if has_child[j] {
            continue;
        }
        let Some(Some(par)) = parents.get(j) else { continue };
        if p.dot(upv) - lowest > height * 0.2 {
            continue;
        }
        let d = *p - positions[*par];
        fwd += d - upv * d.dot(upv);
    }
    let forward = if fwd.length() > height * 1e-3 {
        let mut best = 0;
        for i in 0..3 {
            if i != up_i && fwd[i].abs() > fwd[best].abs() || best == up_i {
                best = i;
            }
        }
        Axis::from_index(best, fwd[best] >= 0.0)
    } else {
        Axis::from_index(depth, true)
    };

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
