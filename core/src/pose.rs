//! Forward kinematics over caller-owned buffers.

use glam::Mat4;

use crate::{math::Transform, skeleton::Skeleton};

/// Computes model-space matrices from local transforms: `out[j] = out[parent] * local[j]`.
///
/// Uses the depth-first invariant (`parent < child`), so it is one forward loop with no allocation.
/// Only `min(local.len(), out.len(), skeleton.len())` joints are written; callers size both
/// buffers to `skeleton.len()`.
pub fn local_to_model(skeleton: &Skeleton, local: &[Transform], out: &mut [Mat4]) {
    let n = skeleton.len().min(local.len()).min(out.len());
    let parents = skeleton.parents();
    for j in 0..n {
        let m = local[j].to_mat4();
        out[j] = match parents[j] {
            Some(p) => out[p] * m,
            None => m,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{RawJoint, RawSkeleton};
    use glam::{Quat, Vec3};

    #[test]
    fn chain_positions() {
        let raw = RawSkeleton {
            joints: vec![
                RawJoint::new("root", None, Transform::from_translation(Vec3::new(0.0, 1.0, 0.0))),
                RawJoint::new(
                    "a",
                    Some(0),
                    Transform::from_translation_rotation(Vec3::X, Quat::from_rotation_z(std::f32::consts::FRAC_PI_2)),
                ),
                RawJoint::new("b", Some(1), Transform::from_translation(Vec3::X)),
            ],
        };
        let (s, _) = Skeleton::from_raw(&raw).unwrap();
        let p = s.rest_positions();
        assert!(p[1].abs_diff_eq(Vec3::new(1.0, 1.0, 0.0), 1e-6));
        assert!(p[2].abs_diff_eq(Vec3::new(1.0, 2.0, 0.0), 1e-6));
    }
}
