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

/// `values` smoothed over time by a Gaussian of `sigma` samples (weights renormalised at the
/// ends, so a constant stays constant and nothing is pulled toward zero there). Smoothing keeps
/// a straight line straight, and turns a corner in a trajectory (a velocity that jumps) into a
/// curve, so what it returns has no pops. `sigma` below a tenth of a sample returns the values.
#[must_use]
pub fn gaussian_smooth<T>(values: &[T], sigma: f32) -> Vec<T>
where
    T: Copy + Default + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>,
{
    if sigma < 0.1 || values.len() < 2 {
        return values.to_vec();
    }
    let radius = (sigma * 3.0).ceil() as usize;
    let kernel: Vec<f32> = (0..=radius).map(|k| (-0.5 * (k as f32 / sigma).powi(2)).exp()).collect();
    let n = values.len();
    (0..n)
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(radius), (i + radius).min(n - 1));
            let (mut sum, mut weight) = (T::default(), 0.0f32);
            for (j, v) in values.iter().enumerate().take(hi + 1).skip(lo) {
                let w = kernel[i.abs_diff(j)];
                sum = sum + *v * w;
                weight += w;
            }
            sum * (1.0 / weight)
        })
        .collect()
}

/// A ramp `max(x, 0)` rounded over `-width..width` (a parabola there), so it has no corner: a
/// limit switched on with it does not jerk.
#[must_use]
pub fn soft_ramp(x: f32, width: f32) -> f32 {
    if width <= 0.0 || x >= width {
        x.max(0.0)
    } else if x <= -width {
        0.0
    } else {
        (x + width) * (x + width) / (4.0 * width)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_smoothing_keeps_lines_and_rounds_corners() {
        // A straight line stays (inside, away from the ends); a constant stays at the ends too.
        let line: Vec<f32> = (0..50).map(|i| 2.0 * i as f32 + 1.0).collect();
        let s = gaussian_smooth(&line, 3.0);
        for i in 10..40 {
            assert!((s[i] - line[i]).abs() < 1e-3, "{i}: {} vs {}", s[i], line[i]);
        }
        let flat = gaussian_smooth(&[5.0f32; 20], 4.0);
        assert!(flat.iter().all(|v| (v - 5.0).abs() < 1e-5));
        // A corner (a rate that jumps from 0 to 1) becomes gradual: the rate changes by small steps.
        let corner: Vec<f32> = (0..60).map(|i| (i as f32 - 30.0).max(0.0)).collect();
        let s = gaussian_smooth(&corner, 4.0);
        let rate: Vec<f32> = s.windows(2).map(|w| w[1] - w[0]).collect();
        let jump = rate.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f32::max);
        assert!(jump < 0.15, "the rate still jumps by {jump}");
        assert_eq!(gaussian_smooth(&[1.0f32, 2.0], 0.0), vec![1.0, 2.0]);
    }

    #[test]
    fn soft_ramp_has_no_corner() {
        assert_eq!(soft_ramp(-1.0, 0.1), 0.0);
        assert_eq!(soft_ramp(1.0, 0.1), 1.0);
        assert!((soft_ramp(0.1, 0.1) - 0.1).abs() < 1e-6 && soft_ramp(-0.1, 0.1).abs() < 1e-6);
        // Slopes just inside each end of the rounded part match the straight parts.
        let slope = |x: f32| (soft_ramp(x + 1e-3, 0.1) - soft_ramp(x - 1e-3, 0.1)) / 2e-3;
        assert!(slope(-0.099).abs() < 0.02 && (slope(0.099) - 1.0).abs() < 0.02);
    }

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
