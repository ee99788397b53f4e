//! Rigid transforms with scale, on top of glam.

use glam::{Mat4, Quat, Vec3};

/// A local or model transform: scale, then rotate, then translate (`T * R * S`), as in glTF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Translation in the parent's units.
    pub translation: Vec3,
    /// Unit rotation quaternion.
    pub rotation: Quat,
    /// Per-axis scale (1 for BVH).
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// No translation, rotation or scale.
    pub const IDENTITY: Self = Self { translation: Vec3::ZERO, rotation: Quat::IDENTITY, scale: Vec3::ONE };

    /// A pure translation.
    #[must_use]
    pub fn from_translation(translation: Vec3) -> Self {
        Self { translation, ..Self::IDENTITY }
    }

    /// Translation and rotation, unit scale.
    #[must_use]
    pub fn from_translation_rotation(translation: Vec3, rotation: Quat) -> Self {
        Self { translation, rotation, scale: Vec3::ONE }
    }

    /// The matrix `T * R * S`.
    #[must_use]
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// Decomposes an affine matrix (shear is dropped). Rotation is normalised.
    #[must_use]
    pub fn from_mat4(m: &Mat4) -> Self {
        let (scale, rotation, translation) = m.to_scale_rotation_translation();
        Self { translation, rotation: rotation.normalize(), scale }
    }

    /// True when every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.translation.is_finite() && self.rotation.is_finite() && self.scale.is_finite()
    }
}

/// Angle in radians between two unit quaternions (0..=pi), treating q and -q as equal.
#[must_use]
pub fn quat_angle(a: Quat, b: Quat) -> f32 {
    // atan2 form: accurate near zero, where acos of a dot product loses precision.
    let d = a.conjugate() * b;
    2.0 * d.xyz().length().atan2(d.w.abs())
}

/// Makes consecutive quaternions take the short way (flips `q` into the hemisphere of `prev`).
#[must_use]
pub fn same_hemisphere(prev: Quat, q: Quat) -> Quat {
    if prev.dot(q) < 0.0 { -q } else { q }
}

/// Smooth 0..1 ease of `x` clamped to 0..1 (zero slope at both ends).
#[must_use]
pub fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mat4_round_trip() {
        let t = Transform {
            translation: Vec3::new(1.0, 2.0, 3.0),
            rotation: Quat::from_rotation_y(0.7),
            scale: Vec3::splat(0.01),
        };
        let back = Transform::from_mat4(&t.to_mat4());
        assert!(back.translation.abs_diff_eq(t.translation, 1e-5));
        assert!(quat_angle(back.rotation, t.rotation) < 1e-4);
        assert!(back.scale.abs_diff_eq(t.scale, 1e-6));
    }

    #[test]
    fn angle_between_quats() {
        let a = Quat::from_rotation_x(0.3);
        let b = Quat::from_rotation_x(0.8);
        assert!((quat_angle(a, b) - 0.5).abs() < 1e-5);
        assert!(quat_angle(a, -a) < 1e-3);
    }
}
