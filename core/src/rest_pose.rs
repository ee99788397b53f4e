//! What kind of rest pose a skeleton has (T-pose, A-pose, other), from its geometry alone.
//!
//! The arms are found without names: the highest joint from which two long chains branch to
//! opposite sides, above the root. The angle of each arm (shoulder to farthest joint) below the
//! horizontal gives the kind.

use glam::Vec3;
use serde::Serialize;

use crate::skeleton::Skeleton;

/// Rest-pose kind from the angle of the arms below the horizontal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum RestPoseKind {
    /// Arms within 20° of horizontal.
    #[serde(rename = "T-pose")]
    TPose,
    /// Arms 20°–65° below horizontal.
    #[serde(rename = "A-pose")]
    APose,
    /// Anything else: arms down or up, or no arms found.
    #[serde(rename = "other")]
    Other,
}

impl RestPoseKind {
    /// `T-pose`, `A-pose` or `other`.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::TPose => "T-pose",
            Self::APose => "A-pose",
            Self::Other => "other",
        }
    }
}

/// The classified rest pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct RestPose {
    /// T, A or other.
    pub kind: RestPoseKind,
    /// Mean angle of the two arms below the horizontal, degrees (`None` when no arms were found).
    pub arm_angle_below_horizontal: Option<f32>,
}

/// Classifies the rest pose of `skeleton` with `up` as the up direction.
#[must_use]
pub fn classify(skeleton: &Skeleton, up: Vec3) -> RestPose {
    let p = skeleton.rest_positions();
    classify_positions(skeleton, &p, up)
}

/// Classifies a pose given by model-space joint positions.
#[must_use]
pub fn classify_positions(skeleton: &Skeleton, p: &[Vec3], up: Vec3) -> RestPose {
    let none = RestPose { kind: RestPoseKind::Other, arm_angle_below_horizontal: None };
    let n = skeleton.len();
    if n < 3 || p.len() != n {
        return none;
    }
    let (lo, hi) = p.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), x| (a.min(x.dot(up)), b.max(x.dot(up))));
    let h = hi - lo;
    if h <= 0.0 {
        return none;
    }
    // Subtree membership via the depth-first invariant: subtree of j is j..end[j].
    let mut end = vec![0usize; n];
    for j in (0..n).rev() {
        end[j] = end[j].max(j + 1);
        if let Some(par) = skeleton.parent(j) {
            end[par] = end[par].max(end[j]);
        }
    }
    let horiz = |v: Vec3| v - up * v.dot(up);
    let root_h = p[0].dot(up);
    // (score, chest, armA, armB); score = sideways reach of both chains (arms reach farther
    // sideways than ears, hair or tails, whatever the pose).
    let mut best: Option<(f32, usize, usize, usize)> = None;
    for c in 0..n {
        if p[c].dot(up) < root_h + 0.1 * h {
            continue;
        }
        // Children whose subtree reaches far sideways.
        let mut arms: Vec<(usize, Vec3)> = Vec::new();
        for ch in skeleton.children(c) {
            let far =
                (ch..end[ch]).max_by(|&a, &b| horiz(p[a] - p[c]).length().total_cmp(&horiz(p[b] - p[c]).length()));
            let Some(far) = far else { continue };
            let lat = horiz(p[far] - p[c]);
            if (p[far] - p[c]).length() > 0.2 * h && lat.length() > 0.05 * h {
                arms.push((ch, lat));
            }
        }
        for a in 0..arms.len() {
            for b in a + 1..arms.len() {
                if arms[a].1.normalize().dot(arms[b].1.normalize()) < -0.5 {
                    let score = arms[a].1.length() + arms[b].1.length();
                    if best.is_none_or(|bst| score > bst.0 * 1.001) {
                        best = Some((score, c, arms[a].0, arms[b].0));
                    }
                }
            }
        }
    }
    let Some((_, chest, a, b)) = best else { return none };
    let angle = |arm: usize| -> f32 {
        // Shoulder: first joint of the arm chain at least 6 % of the height from the branch point.
        let mut s = arm;
        let mut cur = arm;
        loop {
            if (p[cur] - p[chest]).length() >= 0.06 * h {
                s = cur;
                break;
            }
            let next = skeleton.children(cur).max_by(|&x, &y| (end[x] - x).cmp(&(end[y] - y)));
            match next {
                Some(nx) => cur = nx,
                None => break,
            }
        }
        let far = (s..end[s]).max_by(|&x, &y| (p[x] - p[s]).length().total_cmp(&(p[y] - p[s]).length())).unwrap_or(s);
        let d = p[far] - p[s];
        if d.length() <= 0.0 {
            return 90.0;
        }
        (-d.normalize().dot(up)).clamp(-1.0, 1.0).asin().to_degrees()
    };
    let deg = 0.5 * (angle(a) + angle(b));
    let kind = if deg.abs() < 20.0 {
        RestPoseKind::TPose
    } else if (20.0..65.0).contains(&deg) {
        RestPoseKind::APose
    } else {
        RestPoseKind::Other
    };
    RestPose { kind, arm_angle_below_horizontal: Some(deg) }
}
