//! One keyframed channel (translation, rotation or scale) with glTF interpolation.

use glam::{Quat, Vec3};

/// How values between keys are computed (glTF `sampler.interpolation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Hold the previous key.
    Step,
    /// Linear for vectors, shortest-path slerp for rotations.
    #[default]
    Linear,
    /// Cubic Hermite spline; every key stores in-tangent, value, out-tangent.
    CubicSpline,
}

/// Why a track was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// No keys.
    #[error("track has no keys")]
    Empty,
    /// Key and value counts disagree.
    #[error("track has {times} key times but {values} values (expected {expected})")]
    CountMismatch {
        /// Key times.
        times: usize,
        /// Values given.
        values: usize,
        /// Values expected.
        expected: usize,
    },
    /// Times not strictly increasing or not finite.
    #[error("key time #{0} is not finite or not after the previous key")]
    BadTime(usize),
    /// A value is NaN or infinite.
    #[error("value #{0} is NaN or infinite")]
    NonFinite(usize),
}

/// Values a track can hold.
pub trait Animatable: Copy {
    /// Linear blend (slerp for quaternions).
    fn lerp(a: Self, b: Self, t: f32) -> Self;
    /// Hermite spline `p0*h00 + m0*h10 + p1*h01 + m1*h11` (normalised for quaternions).
    fn hermite(p0: Self, m0: Self, p1: Self, m1: Self, h: [f32; 4]) -> Self;
    /// True when finite.
    fn finite(&self) -> bool;
}

impl Animatable for Vec3 {
    fn lerp(a: Self, b: Self, t: f32) -> Self {
        a.lerp(b, t)
    }
    fn hermite(p0: Self, m0: Self, p1: Self, m1: Self, h: [f32; 4]) -> Self {
        p0 * h[0] + m0 * h[1] + p1 * h[2] + m1 * h[3]
    }
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

impl Animatable for Quat {
    fn lerp(a: Self, b: Self, t: f32) -> Self {
        a.slerp(b, t)
    }
    fn hermite(p0: Self, m0: Self, p1: Self, m1: Self, h: [f32; 4]) -> Self {
        let v = glam::Vec4::from(p0) * h[0]
            + glam::Vec4::from(m0) * h[1]
            + glam::Vec4::from(p1) * h[2]
            + glam::Vec4::from(m1) * h[3];
        Quat::from_vec4(v).normalize()
    }
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

/// Keys of one channel. Invariant: at least one key, times strictly increasing and finite,
/// `values.len() == times.len()` (times 3 for cubic splines), all values finite.
#[derive(Clone, Debug, PartialEq)]
pub struct Track<T> {
    times: Vec<f32>,
    values: Vec<T>,
    interpolation: Interpolation,
    /// Key spacing when keys are evenly spaced (BVH, baked clips): the key is found directly.
    step: Option<f32>,
}

impl<T: Animatable> Track<T> {
    /// Validates and builds a track.
    pub fn new(times: Vec<f32>, values: Vec<T>, interpolation: Interpolation) -> Result<Self, TrackError> {
        if times.is_empty() {
            return Err(TrackError::Empty);
        }
        let expected = if interpolation == Interpolation::CubicSpline { times.len() * 3 } else { times.len() };
        if values.len() != expected {
            return Err(TrackError::CountMismatch { times: times.len(), values: values.len(), expected });
        }
        for (i, &t) in times.iter().enumerate() {
            if !t.is_finite() || (i > 0 && t <= times[i - 1]) {
                return Err(TrackError::BadTime(i));
            }
        }
        if let Some(i) = values.iter().position(|v| !v.finite()) {
            return Err(TrackError::NonFinite(i));
        }
        let step = uniform_step(&times);
        Ok(Self { times, values, interpolation, step })
    }

    /// Key times in seconds.
    #[must_use]
    pub fn times(&self) -> &[f32] {
        &self.times
    }

    /// Key values (for cubic splines: in-tangent, value, out-tangent per key).
    #[must_use]
    pub fn values(&self) -> &[T] {
        &self.values
    }

    /// Interpolation mode.
    #[must_use]
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// Value at key `k` (the key's value, not a tangent).
    #[must_use]
    pub fn key_value(&self, k: usize) -> T {
        match self.interpolation {
            Interpolation::CubicSpline => self.values[k * 3 + 1],
            _ => self.values[k],
        }
    }

    /// Samples at time `t`, clamped to the first and last key. Never allocates.
    #[must_use]
    pub fn sample(&self, t: f32) -> T {
        let n = self.times.len();
        let first = self.times[0];
        let last = self.times[n - 1];
        if n == 1 || t.is_nan() || t <= first {
            return self.key_value(0);
        }
        if t >= last {
            return self.key_value(n - 1);
        }
        // Index of the first key after t; 1..n because first < t < last. Evenly spaced keys:
        // guess from the step and correct by a key or two; otherwise binary search.
        let k1 = match self.step {
            Some(step) => {
                let mut k = (((t - first) / step) as usize + 1).clamp(1, n - 1);
                while k > 1 && self.times[k - 1] > t {
                    k -= 1;
                }
                while k < n - 1 && self.times[k] <= t {
                    k += 1;
                }
                k
            }
            None => self.times.partition_point(|&x| x <= t),
        };
        let k0 = k1 - 1;
        let (t0, t1) = (self.times[k0], self.times[k1]);
        if t == t0 {
            // Sampling on a key (baking at the file's own frame times): no interpolation.
            return self.key_value(k0);
        }
        let dt = t1 - t0;
        let u = ((t - t0) / dt).clamp(0.0, 1.0);
        match self.interpolation {
            Interpolation::Step => self.values[k0],
            Interpolation::Linear => T::lerp(self.values[k0], self.values[k1], u),
            Interpolation::CubicSpline => {
                let (u2, u3) = (u * u, u * u * u);
                let h = [2.0 * u3 - 3.0 * u2 + 1.0, dt * (u3 - 2.0 * u2 + u), -2.0 * u3 + 3.0 * u2, dt * (u3 - u2)];
                let p0 = self.values[k0 * 3 + 1];
                let m0 = self.values[k0 * 3 + 2];
                let p1 = self.values[k1 * 3 + 1];
                let m1 = self.values[k1 * 3];
                T::hermite(p0, m0, p1, m1, h)
            }
        }
    }
}

/// The common spacing of the key times, if they are evenly spaced (within 0.1 %).
fn uniform_step(times: &[f32]) -> Option<f32> {
    if times.len() < 3 {
        return None;
    }
    let step = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f32;
    let even = times.windows(2).all(|w| ((w[1] - w[0]) - step).abs() <= step * 1e-3);
    (even && step > 0.0).then_some(step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_step_cubic() {
        let lin = Track::new(vec![0.0, 1.0], vec![Vec3::ZERO, Vec3::X * 2.0], Interpolation::Linear).unwrap();
        assert!(lin.sample(0.25).abs_diff_eq(Vec3::X * 0.5, 1e-6));
        assert_eq!(lin.sample(-1.0), Vec3::ZERO);
        assert_eq!(lin.sample(5.0), Vec3::X * 2.0);
        let step = Track::new(vec![0.0, 1.0], vec![Vec3::ZERO, Vec3::X], Interpolation::Step).unwrap();
        assert_eq!(step.sample(0.99), Vec3::ZERO);
        // Zero tangents: a smoothstep between the two values; value at the middle is the mean.
        let cub = Track::new(
            vec![0.0, 2.0],
            vec![Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Vec3::Y * 4.0, Vec3::ZERO],
            Interpolation::CubicSpline,
        )
        .unwrap();
        assert!(cub.sample(1.0).abs_diff_eq(Vec3::Y * 2.0, 1e-5));
        assert!(cub.sample(0.5).y < 1.0);
    }

    #[test]
    fn evenly_spaced_keys_sample_like_a_search() {
        let times: Vec<f32> = (0..100).map(|i| i as f32 * 0.1).collect();
        let values: Vec<Vec3> = (0..100).map(|i| Vec3::splat((i * i) as f32)).collect();
        let even = Track::new(times.clone(), values.clone(), Interpolation::Linear).unwrap();
        assert!(even.step.is_some());
        let mut jittered = times.clone();
        jittered[50] += 0.03;
        let uneven = Track::new(jittered, values, Interpolation::Linear).unwrap();
        assert!(uneven.step.is_none());
        for k in 0..1000 {
            let t = k as f32 * 0.00991;
            let a = even.sample(t);
            // Reference: linear search.
            let i = times.iter().rposition(|&x| x <= t).unwrap_or(0).min(98);
            let u = ((t - times[i]) / 0.1).clamp(0.0, 1.0);
            let b = even.values()[i].lerp(even.values()[i + 1], u);
            assert!(a.abs_diff_eq(b, 1e-2 * b.length().max(1.0)), "t={t}: {a} vs {b}");
        }
    }

    #[test]
    fn slerp_rotation() {
        let q = Track::new(vec![0.0, 1.0], vec![Quat::IDENTITY, Quat::from_rotation_y(1.0)], Interpolation::Linear)
            .unwrap();
        assert!(crate::math::quat_angle(q.sample(0.5), Quat::from_rotation_y(0.5)) < 1e-4);
    }

    #[test]
    fn invalid_tracks() {
        assert_eq!(Track::<Vec3>::new(vec![], vec![], Interpolation::Linear).unwrap_err(), TrackError::Empty);
        assert_eq!(
            Track::new(vec![0.0, 0.0], vec![Vec3::ZERO; 2], Interpolation::Linear).unwrap_err(),
            TrackError::BadTime(1)
        );
        assert!(matches!(
            Track::new(vec![0.0], vec![Vec3::ZERO; 2], Interpolation::Linear).unwrap_err(),
            TrackError::CountMismatch { .. }
        ));
        assert_eq!(
            Track::new(vec![0.0], vec![Vec3::NAN], Interpolation::Linear).unwrap_err(),
            TrackError::NonFinite(0)
        );
    }
}
