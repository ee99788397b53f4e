//! What a view keeps in frame: the whole skinned mesh, not only the skeleton.
//!
//! A skeleton's joints sit inside the body: a big-headed avatar's head joint is at the base of
//! the skull, a skirt or a cape reaches well past the legs. Framing the joints alone cuts those
//! off. Each joint gets, once per character, the box (in its own frame at the bind pose) around
//! the vertices it weighs most; posed with its joint, the boxes' corners bound the mesh as rigid
//! parts, so framing the joints and the corners fits what is drawn. Skinning every vertex per
//! frame would be exact but costs a pass over the whole mesh; eight corners a joint do not.

use glam::{Mat4, Vec3};
use retarget_core::{Imported, Transform, retarget::world_from_model};

/// Per skeleton joint, the box (min, max) around the mesh vertices that joint weighs most, in the
/// joint's own frame at the bind pose; `None` for a joint no vertex follows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshBoxes(pub Vec<Option<(Vec3, Vec3)>>);

impl MeshBoxes {
    /// The boxes of every skinned and rigid mesh of a character (none for a skeleton alone).
    #[must_use]
    pub fn of(im: &Imported) -> Self {
        let n = im.skeleton.len();
        let mut boxes: Vec<Option<(Vec3, Vec3)>> = vec![None; n];
        for mesh in &im.meshes {
            let Some((ibm, rigid)) = crate::render::bind_matrices(im, mesh) else { continue };
            for prim in &mesh.primitives {
                for (v, pos) in prim.positions.iter().enumerate() {
                    let joint = match (rigid, &prim.joints, &prim.weights) {
                        (Some(j), _, _) => Some(j),
                        (None, Some(js), Some(ws)) => js.get(v).zip(ws.get(v)).and_then(|(js, ws)| dominant(js, ws)),
                        _ => None,
                    };
                    let Some(j) = joint.filter(|&j| j < n) else { continue };
                    let q = ibm[j].transform_point3(Vec3::from(*pos));
                    if !q.is_finite() {
                        continue;
                    }
                    let b = boxes[j].get_or_insert((q, q));
                    *b = (b.0.min(q), b.1.max(q));
                }
            }
        }
        Self(boxes)
    }

    /// Whether no joint carries a box (no mesh, or none that follows the skeleton).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(Option::is_none)
    }

    /// Appends to `out` the world (Y-up metres) corners of every box, posed with `pose`.
    pub fn add_corners(&self, im: &Imported, pose: &[Transform], out: &mut Vec<Vec3>) {
        if self.is_empty() || pose.len() != im.skeleton.len() || self.0.len() != pose.len() {
            return;
        }
        let mut model = vec![Mat4::IDENTITY; pose.len()];
        retarget_core::pose::local_to_model(&im.skeleton, pose, &mut model);
        let world = Mat4::from_scale_rotation_translation(
            Vec3::splat(im.frame.metres_per_unit),
            world_from_model(&im.frame),
            Vec3::ZERO,
        );
        for (m, b) in model.iter().zip(&self.0) {
            let Some((lo, hi)) = b else { continue };
            let to_world = world * *m;
            for k in 0..8 {
                let c = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                out.push(to_world.transform_point3(c));
            }
        }
    }
}

/// Every vertex of every mesh skinned on the CPU (linear blend, as the shader does), in world
/// (Y-up) metres: exact, but a pass over the whole mesh, for checks and one-off measures rather
/// than every frame.
#[must_use]
pub fn skinned_vertices(im: &Imported, pose: &[Transform]) -> Vec<Vec3> {
    let mut out = Vec::new();
    for mesh in &im.meshes {
        let Some((ibm, rigid)) = crate::render::bind_matrices(im, mesh) else { continue };
        let skin = crate::render::skin_matrices(im, pose, &ibm);
        for prim in &mesh.primitives {
            let at = |j: usize, p: Vec3| skin.get(j).map(|m| Mat4::from_cols_array(m).transform_point3(p));
            for (v, pos) in prim.positions.iter().enumerate() {
                let p = Vec3::from(*pos);
                let q = match (rigid, &prim.joints, &prim.weights) {
                    (Some(j), _, _) => at(j, p),
                    (None, Some(js), Some(ws)) => js.get(v).zip(ws.get(v)).and_then(|(js, ws)| {
                        (0..4).try_fold(Vec3::ZERO, |sum, k| Some(sum + at(usize::from(js[k]), p)? * ws[k]))
                    }),
                    _ => None,
                };
                out.extend(q);
            }
        }
    }
    out
}

/// The joint a vertex weighs most (the first of equal weights); `None` when every weight is zero.
fn dominant(joints: &[u16; 4], weights: &[f32; 4]) -> Option<usize> {
    let (k, w) = weights.iter().enumerate().fold((0, 0.0_f32), |best, (k, &w)| if w > best.1 { (k, w) } else { best });
    (w > 0.0).then(|| usize::from(joints[k]))
}

#[cfg(test)]
mod tests {
    use glam::Quat;

    use super::*;

    fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
        points.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
    }

    /// The demo character with its head inflated 2.5 times about the head joint: a big-headed
    /// avatar, whose head reaches well above every joint.
    fn big_headed_demo() -> Imported {
        let mut im = retarget_core::behavior::demo::character().expect("demo");
        let map = retarget_core::mapping::JointMap::from_report(&retarget_core::mapping::auto_map_imported(&im));
        let head = retarget_core::mapping::bone("head").and_then(|b| map.get(b)).expect("head");
        let meshes = std::mem::take(&mut im.meshes);
        let mut inflated = meshes.clone();
        for (mesh, out) in meshes.iter().zip(&mut inflated) {
            let Some((ibm, _)) = crate::render::bind_matrices(&im, mesh) else { continue };
            let centre = ibm[head].inverse().transform_point3(Vec3::ZERO);
            for (prim, out) in mesh.primitives.iter().zip(&mut out.primitives) {
                let (Some(js), Some(ws)) = (&prim.joints, &prim.weights) else { continue };
                for (v, p) in out.positions.iter_mut().enumerate() {
                    if dominant(&js[v], &ws[v]) == Some(head) {
                        *p = (centre + (Vec3::from(*p) - centre) * 2.5).to_array();
                    }
                }
            }
        }
        im.meshes = inflated;
        im
    }

    #[test]
    fn the_boxes_bound_the_skinned_mesh_at_rest_and_posed() {
        let im = big_headed_demo();
        let boxes = MeshBoxes::of(&im);
        assert!(!boxes.is_empty());
        let rest = im.skeleton.rest_local().to_vec();
        // Posed: every joint bent a little about a different axis, the arms a lot.
        let mut posed = rest.clone();
        for (j, t) in posed.iter_mut().enumerate() {
            let axis = Vec3::new((j % 3) as f32, 1.0, ((j + 1) % 2) as f32).normalize();
            t.rotation = (t.rotation * Quat::from_axis_angle(axis, 0.35)).normalize();
        }
        for (what, pose) in [("rest", &rest), ("posed", &posed)] {
            let mesh = skinned_vertices(&im, pose);
            let joints = crate::render::world_positions(&im, pose);
            let (mlo, mhi) = bounds(&mesh);
            let (jlo, jhi) = bounds(&joints);
            let size = (mhi - mlo).length();
            // The mesh reaches well past the joints (the big head) ...
            let past = (mhi - jhi).max(jlo - mlo).max_element();
            assert!(past > 0.05 * size, "{what}: the mesh reaches only {past} m past the joints");
            // ... and the joints with the corners bound it (blended vertices within a little).
            let mut framed = joints.clone();
            boxes.add_corners(&im, pose, &mut framed);
            let (flo, fhi) = bounds(&framed);
            let out = (mhi - fhi).max(flo - mlo).max_element();
            assert!(out < 0.01 * size, "{what}: the mesh reaches {out} m past the framed box ({size} m mesh)");
            // Not much larger than the mesh either: the frame stays tight.
            let slack = (fhi - mhi).max(mlo - flo).max_element();
            assert!(slack < 0.1 * size, "{what}: the framed box is {slack} m larger than the mesh");
        }
    }

    #[test]
    fn a_skeleton_alone_has_no_boxes() {
        let im = Imported::from_motion(retarget_core::canonical::skeleton(), Vec::new());
        let boxes = MeshBoxes::of(&im);
        assert!(boxes.is_empty());
        let mut out = Vec::new();
        boxes.add_corners(&im, im.skeleton.rest_local(), &mut out);
        assert!(out.is_empty());
    }
}
