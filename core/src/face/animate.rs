//! Canonical face curves onto one character: its own morph targets' weights through its face
//! map, and how far its jaw opens where the jaw drives a shape.

use glam::{Quat, Vec3};

use super::{FaceMap, FaceSources, speech::FaceCurves};
use crate::{CoordinateFrame, io::gltf::MorphWeights, math::Transform, skeleton::Skeleton};

/// How far a full jaw opening turns the jaw, degrees.
pub const JAW_OPEN_DEGREES: f32 = 22.0;

/// A character's face over time: its morph weights and its jaw opening (0..1 per sample).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaceAnimation {
    /// Weights of the character's own morph targets, per mesh.
    pub morphs: MorphWeights,
    /// How far the jaw opens, 0..1 of a full opening, per sample; `None` where no shape moves it.
    pub jaw: Option<Vec<f32>>,
}

impl FaceAnimation {
    /// The weight curve of one mesh's target, per sample.
    #[must_use]
    pub fn target_curve(&self, mesh: usize, target: usize) -> Option<Vec<f32>> {
        let (_, n, w) = self.morphs.meshes.iter().find(|(m, _, _)| *m == mesh)?;
        (target < *n).then(|| w.chunks(*n).map(|c| c[target]).collect())
    }
}

/// `curves` on the character whose face map is `map` and morph targets `sources`: each curve's
/// weight times each of its entry's binds, summed per target and clamped to 0..1; likewise the
/// jaw. Shapes the map does not have are left out.
#[must_use]
pub fn animate(curves: &FaceCurves, map: &FaceMap, sources: &FaceSources) -> FaceAnimation {
    let frames = curves.frames;
    // Targets per mesh, in mesh order.
    let mut meshes: Vec<(usize, usize)> = Vec::new();
    for t in &sources.targets {
        match meshes.iter_mut().find(|(m, _)| *m == t.mesh) {
            Some((_, n)) => *n = (*n).max(t.index + 1),
            None => meshes.push((t.mesh, t.index + 1)),
        }
    }
    let mut weights: Vec<Vec<f32>> = meshes.iter().map(|(_, n)| vec![0.0; frames * n]).collect();
    let mut used = vec![false; meshes.len()];
    let mut jaw: Option<Vec<f32>> = None;
    for (shape, curve) in &curves.curves {
        let Some(entry) = map.get(shape) else { continue };
        for b in &entry.binds {
            let Some(k) = meshes.iter().position(|(m, n)| *m == b.mesh && b.target < *n) else { continue };
            let n = meshes[k].1;
            used[k] = true;
            for (f, w) in curve.iter().enumerate().take(frames) {
                weights[k][f * n + b.target] += w * b.weight;
            }
        }
        if let Some(j) = entry.jaw {
            let out = jaw.get_or_insert_with(|| vec![0.0; frames]);
            for (o, w) in out.iter_mut().zip(curve) {
                *o += w * j;
            }
        }
    }
    for w in weights.iter_mut().flatten() {
        *w = w.clamp(0.0, 1.0);
    }
    if let Some(j) = &mut jaw {
        for w in j.iter_mut() {
            *w = w.clamp(0.0, 1.0);
        }
    }
    let morphs = MorphWeights {
        meshes: meshes
            .iter()
            .zip(weights)
            .zip(used)
            .filter(|(_, used)| *used)
            .map(|((&(m, n), w), _)| (m, n, w))
            .collect(),
    };
    FaceAnimation { morphs, jaw }
}

/// `frames` poses of the character standing at rest with its `jaw` joint opened by `opening`
/// (see [`open_jaw`]).
#[must_use]
pub fn jaw_poses(
    skeleton: &Skeleton,
    frame: &CoordinateFrame,
    jaw: Option<usize>,
    opening: Option<&[f32]>,
    frames: usize,
) -> Vec<Vec<Transform>> {
    let mut poses = vec![skeleton.rest_local().to_vec(); frames];
    if let (Some(jaw), Some(opening)) = (jaw, opening) {
        open_jaw(skeleton, frame, jaw, opening, &mut poses);
    }
    poses
}

/// Opens the `jaw` joint of each pose by `opening` (0..1 of [`JAW_OPEN_DEGREES`], per pose) on
/// top of the pose's own jaw rotation, about the character's side-to-side axis, the chin going
/// down.
pub fn open_jaw(
    skeleton: &Skeleton,
    frame: &CoordinateFrame,
    jaw: usize,
    opening: &[f32],
    poses: &mut [Vec<Transform>],
) {
    if jaw >= skeleton.len() {
        return;
    }
    let model = skeleton.rest_model();
    let up = frame.up.vector();
    let forward = frame.forward.vector();
    let side = up.cross(forward).normalize_or_zero();
    if side == Vec3::ZERO {
        return;
    }
    // Where the jaw points: to its first child, else forward.
    let at = model[jaw].w_axis.truncate();
    let tip = skeleton.children(jaw).next().map_or(at + forward, |c| model[c].w_axis.truncate());
    let dir = (tip - at).normalize_or(forward);
    // The turn about `side` that takes the chin down.
    let sign = if Quat::from_axis_angle(side, 0.1).mul_vec3(dir).dot(up) < dir.dot(up) { 1.0 } else { -1.0 };
    let parent_rot = skeleton.parent(jaw).map_or(Quat::IDENTITY, |p| {
        let (_, r, _) = model[p].to_scale_rotation_translation();
        r.normalize()
    });
    let local_axis = (parent_rot.inverse() * side).normalize_or(Vec3::X);
    for (pose, w) in poses.iter_mut().zip(opening) {
        if let Some(j) = pose.get_mut(jaw) {
            let turn = Quat::from_axis_angle(local_axis, sign * w * JAW_OPEN_DEGREES.to_radians());
            j.rotation = (turn * j.rotation).normalize();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::{MorphTarget, auto_face_map};

    #[test]
    fn curves_drive_the_characters_own_targets() {
        let targets = ["viseme_aa", "viseme_O", "eyeBlinkLeft", "eyeBlinkRight", "other"]
            .iter()
            .enumerate()
            .map(|(i, n)| MorphTarget { mesh: 2, mesh_name: "Head".into(), index: i, name: Some((*n).into()) })
            .collect();
        let sources = FaceSources { targets, ..Default::default() };
        let map = auto_face_map(&sources);
        let curves = FaceCurves {
            fps: 10.0,
            frames: 3,
            curves: vec![("aa", vec![0.0, 0.5, 1.0]), ("blink", vec![1.0, 0.0, 0.0]), ("surprised", vec![1.0; 3])],
        };
        let a = animate(&curves, &map, &sources);
        assert_eq!(a.morphs.meshes.len(), 1);
        assert_eq!(a.target_curve(2, 0), Some(vec![0.0, 0.5, 1.0]), "aa drives viseme_aa");
        assert_eq!(a.target_curve(2, 2), Some(vec![1.0, 0.0, 0.0]), "blink drives each eye's");
        assert_eq!(a.target_curve(2, 3), Some(vec![1.0, 0.0, 0.0]));
        assert_eq!(a.target_curve(2, 4), Some(vec![0.0; 3]), "nothing else moves");
        assert_eq!(a.jaw, None);
    }
}
