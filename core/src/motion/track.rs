//! One keyframed channel (translation, rotation or scale) with glTF interpolation.

use std::sync::Arc;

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
    /// The value as a track stores it: rotations unit length (so products of them stay unit and
    /// the per-frame path need not normalise), vectors as given.
    fn stored(self) -> Self;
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
    fn stored(self) -> Self {
        self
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
    fn stored(self) -> Self {
        // Within a few ulps of unit (products of unit rotations, as a BVH reader builds them)
        // it is kept as it is: normalising would change it by no more than that.
        if (self.length_squared() - 1.0).abs() <= 4.0 * f32::EPSILON { self } else { self.normalize() }
    }
}

/// Where a track's values live: its own array, or every `stride`-th element (from `offset`) of a
/// buffer shared by the tracks of a clip, interleaved frame by frame (see [`interleave`]) so a
/// forward playback reads memory in order instead of one stream per joint.
#[derive(Clone)]
enum Keys<T> {
    Own(Vec<T>),
    Shared { data: Arc<Vec<T>>, offset: usize, stride: usize, len: usize },
}

impl<T: Copy> Keys<T> {
    #[inline]
    fn get(&self, i: usize) -> T {
        match self {
            Self::Own(v) => v[i],
            Self::Shared { data, offset, stride, .. } => data[offset + i * stride],
        }
    }

    fn len(&self) -> usize {
        match self {
            Self::Own(v) => v.len(),
            Self::Shared { len, .. } => *len,
        }
    }
}

/// Keys of one channel. Invariant: at least one key, times strictly increasing and finite,
/// `values.len() == times.len()` (times 3 for cubic splines), all values finite.
#[derive(Clone)]
pub struct Track<T> {
    /// Shared by the tracks of one timeline (a clip's tracks are keyed at the same times).
    times: Arc<[f32]>,
    values: Keys<T>,
    interpolation: Interpolation,
    /// Key spacing when keys are evenly spaced (BVH, baked clips): the key is found directly.
    step: Option<f32>,
    /// Every key lies on `times[0] + k * step` within [`GRID_TOLERANCE`] of a step: the key and
    /// the blend are computed without reading the key times.
    grid: bool,
}

/// How far (in steps) a key may sit from its grid time for a track to count as on a grid, and
/// how close to a key a sample is taken as that key.
const GRID_TOLERANCE: f32 = 1e-4;

/// Key times checked once, for the tracks of a clip that share them (a BVH's or a baked clip's
/// every channel): strictly increasing and finite, with their spacing and grid found.
#[derive(Clone, Debug)]
pub struct Timeline {
    times: Arc<[f32]>,
    step: Option<f32>,
    grid: bool,
}

impl Timeline {
    /// Checks `times` and finds whether they are evenly spaced and on a grid.
    ///
    /// # Errors
    /// No times, or a time that is not finite or not after the one before.
    pub fn new(times: Vec<f32>) -> Result<Self, TrackError> {
        if times.is_empty() {
            return Err(TrackError::Empty);
        }
        for (i, &t) in times.iter().enumerate() {
            if !t.is_finite() || (i > 0 && t <= times[i - 1]) {
                return Err(TrackError::BadTime(i));
            }
        }
        let step = uniform_step(&times);
        let grid = step.is_some_and(|step| {
            times.iter().enumerate().all(|(k, &t)| {
                (t - (times[0] + k as f32 * step)).abs() <= GRID_TOLERANCE * step + 4.0 * f32::EPSILON * t.abs()
            })
        });
        Ok(Self { times: times.into(), step, grid })
    }
}

impl<T: Animatable> Track<T> {
    /// Validates and builds a track.
    pub fn new(times: Vec<f32>, values: Vec<T>, interpolation: Interpolation) -> Result<Self, TrackError> {
        let expected = if interpolation == Interpolation::CubicSpline { times.len() * 3 } else { times.len() };
        if !times.is_empty() && values.len() != expected {
            return Err(TrackError::CountMismatch { times: times.len(), values: values.len(), expected });
        }
        Self::on(&Timeline::new(times)?, values, interpolation)
    }

    /// Builds a track keyed at `timeline`'s times (checked once for all the tracks that share
    /// them); the values are checked as [`Track::new`] checks them.
    pub fn on(timeline: &Timeline, values: Vec<T>, interpolation: Interpolation) -> Result<Self, TrackError> {
        let times = &timeline.times;
        let expected = if interpolation == Interpolation::CubicSpline { times.len() * 3 } else { times.len() };
        if values.len() != expected {
            return Err(TrackError::CountMismatch { times: times.len(), values: values.len(), expected });
        }
        let cubic = interpolation == Interpolation::CubicSpline;
        let mut values = values;
        for (i, v) in values.iter_mut().enumerate() {
            // Cubic splines store in-tangent, value, out-tangent: only values are normalised.
            if !cubic || i % 3 == 1 {
                *v = v.stored();
            }
        }
        if let Some(i) = values.iter().position(|v| !v.finite()) {
            return Err(TrackError::NonFinite(i));
        }
        Ok(Self {
            times: Arc::clone(times),
            values: Keys::Own(values),
            interpolation,
            step: timeline.step,
            grid: timeline.grid,
        })
    }

    /// Key times in seconds.
    #[must_use]
    pub fn times(&self) -> &[f32] {
        &self.times
    }

    /// Number of stored values (for cubic splines three per key: in-tangent, value, out-tangent).
    #[must_use]
    pub fn value_count(&self) -> usize {
        self.values.len()
    }

    /// Stored value `i` (for cubic splines: in-tangent, value, out-tangent per key).
    #[must_use]
    pub fn value(&self, i: usize) -> T {
        self.values.get(i)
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
            Interpolation::CubicSpline => self.values.get(k * 3 + 1),
            _ => self.values.get(k),
        }
    }

    /// Samples at time `t`, clamped to the first and last key. Never allocates.
    #[must_use]
    #[inline]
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
        if let (true, Some(step), Interpolation::Linear | Interpolation::Step) =
            (self.grid, self.step, self.interpolation)
        {
            let x = (t - first) / step;
            let k0 = (x as usize).min(n - 2);
            let u = x - k0 as f32;
            // A time computed as `k * period` lands on key k only to within the float error of
            // the product, which grows with k: a few ulps of x, on top of the grid's tolerance.
            let near = GRID_TOLERANCE + 4.0 * f32::EPSILON * x;
            return if u <= near {
                self.values.get(k0)
            } else if u >= 1.0 - near {
                self.values.get(k0 + 1)
            } else if self.interpolation == Interpolation::Step {
                self.values.get(k0)
            } else {
                T::lerp(self.values.get(k0), self.values.get(k0 + 1), u)
            };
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
            Interpolation::Step => self.values.get(k0),
            Interpolation::Linear => T::lerp(self.values.get(k0), self.values.get(k1), u),
            Interpolation::CubicSpline => {
                let (u2, u3) = (u * u, u * u * u);
                let h = [2.0 * u3 - 3.0 * u2 + 1.0, dt * (u3 - 2.0 * u2 + u), -2.0 * u3 + 3.0 * u2, dt * (u3 - u2)];
                let p0 = self.values.get(k0 * 3 + 1);
                let m0 = self.values.get(k0 * 3 + 2);
                let p1 = self.values.get(k1 * 3 + 1);
                let m1 = self.values.get(k1 * 3);
                T::hermite(p0, m0, p1, m1, h)
            }
        }
    }
}

impl<T: Animatable + PartialEq> PartialEq for Track<T> {
    fn eq(&self, other: &Self) -> bool {
        self.times == other.times
            && self.interpolation == other.interpolation
            && self.values.len() == other.values.len()
            && (0..self.values.len()).all(|i| self.values.get(i) == other.values.get(i))
    }
}

impl<T> std::fmt::Debug for Track<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Track")
            .field("keys", &self.times.len())
            .field("first", &self.times.first())
            .field("last", &self.times.last())
            .field("interpolation", &self.interpolation)
            .field("shared", &matches!(self.values, Keys::Shared { .. }))
            .finish_non_exhaustive()
    }
}

/// `m` linear tracks keyed at `timeline`'s times whose values are already laid out frame by
/// frame in one buffer (`data[k * m + i]` is key `k` of track `i`), as [`interleave`] would lay
/// them: a reader that fills the buffer row by row builds the clip without copying it again.
/// Values are checked and normalised as [`Track::new`] does.
///
/// # Errors
/// The buffer does not hold `m` values per key, or a value is not finite.
pub fn shared_tracks<T: Animatable>(
    timeline: &Timeline,
    mut data: Vec<T>,
    m: usize,
) -> Result<Vec<Track<T>>, TrackError> {
    let n = timeline.times.len();
    if data.len() != n.saturating_mul(m) {
        return Err(TrackError::CountMismatch { times: n, values: data.len() / m.max(1), expected: n });
    }
    let mut finite = true;
    for v in &mut data {
        *v = v.stored();
        finite &= v.finite();
    }
    if !finite {
        let i = data.iter().position(|v| !v.finite()).unwrap_or(0);
        return Err(TrackError::NonFinite(i / m.max(1)));
    }
    let data = Arc::new(data);
    Ok((0..m)
        .map(|offset| Track {
            times: Arc::clone(&timeline.times),
            values: Keys::Shared { data: Arc::clone(&data), offset, stride: m, len: n },
            interpolation: Interpolation::Linear,
            step: timeline.step,
            grid: timeline.grid,
        })
        .collect())
}

/// Re-stores the values of tracks that share one key grid (the same key times, linear or step,
/// as every BVH and baked clip has) in one buffer, frame by frame: key `k` of all of them lies
/// together, as ozz-animation lays out its keys for forward playback. Sampling results do not
/// change. Tracks on other grids, cubic splines and groups over `max_values` values are left as
/// they are (the copy briefly holds both layouts).
pub fn interleave<T: Animatable>(tracks: &mut [&mut Track<T>], max_values: usize) {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, t) in tracks.iter().enumerate() {
        if !t.grid
            || t.interpolation == Interpolation::CubicSpline
            || t.times.len() < 2
            || matches!(t.values, Keys::Shared { .. })
        {
            continue;
        }
        match groups.iter_mut().find(|g| tracks[g[0]].times == t.times) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    for g in groups {
        let (n, m) = (tracks[g[0]].times.len(), g.len());
        if m < 2 || n.saturating_mul(m) > max_values || g.iter().any(|&i| tracks[i].values.len() != n) {
            continue;
        }
        let mut data = Vec::with_capacity(n * m);
        for k in 0..n {
            data.extend(g.iter().map(|&i| tracks[i].values.get(k)));
        }
        let data = Arc::new(data);
        for (offset, &i) in g.iter().enumerate() {
            tracks[i].values = Keys::Shared { data: Arc::clone(&data), offset, stride: m, len: n };
        }
    }
}

/// The common spacing of the key times, if they are evenly spaced (within 0.1 %).
fn uniform_step(times: &[f32]) -> Option<f32> {
    if times.len() < 3 {
        return None;
    }
    let step = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f32;
    // Times written as `k * period` in f32 are off by up to an ulp of the time, which outgrows a
    // relative tolerance of the step after a couple of minutes at 120 Hz.
    let even = times.windows(2).all(|w| ((w[1] - w[0]) - step).abs() <= step * 1e-3 + 4.0 * f32::EPSILON * w[1].abs());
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
            let b = even.value(i).lerp(even.value(i + 1), u);
            assert!(a.abs_diff_eq(b, 1e-2 * b.length().max(1.0)), "t={t}: {a} vs {b}");
        }
    }

    #[test]
    fn rotations_are_stored_unit_and_zero_ones_refused() {
        let q = Track::new(
            vec![0.0, 1.0],
            vec![Quat::from_xyzw(0.0, 0.0, 0.0, 2.0), Quat::from_rotation_y(1.0) * 0.5],
            Interpolation::Linear,
        )
        .unwrap();
        assert!((q.value(0).length() - 1.0).abs() < 1e-6 && (q.value(1).length() - 1.0).abs() < 1e-6);
        assert!(crate::math::quat_angle(q.value(1), Quat::from_rotation_y(1.0)) < 1e-5);
        assert_eq!(
            Track::new(vec![0.0], vec![Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)], Interpolation::Linear).unwrap_err(),
            TrackError::NonFinite(0)
        );
    }

    #[test]
    fn interleaved_tracks_sample_as_before() {
        let times: Vec<f32> = (0..50).map(|i| i as f32 / 30.0).collect();
        let mk = |a: f32| {
            let v: Vec<Quat> = (0..50).map(|i| Quat::from_rotation_x(a * i as f32)).collect();
            Track::new(times.clone(), v, Interpolation::Linear).unwrap()
        };
        let (a0, b0) = (mk(0.05), mk(-0.03));
        let (mut a, mut b) = (a0.clone(), b0.clone());
        interleave(&mut [&mut a, &mut b], usize::MAX);
        assert!(matches!(a.values, Keys::Shared { stride: 2, offset: 0, .. }));
        assert!(matches!(b.values, Keys::Shared { stride: 2, offset: 1, .. }));
        assert_eq!(a, a0);
        for k in 0..200 {
            let t = k as f32 * 0.0087;
            assert_eq!(a.sample(t), a0.sample(t));
            assert_eq!(b.sample(t), b0.sample(t));
        }
        // Over budget or on another grid: left alone.
        let (mut c, mut d) = (a0.clone(), b0.clone());
        interleave(&mut [&mut c, &mut d], 99);
        assert!(matches!(c.values, Keys::Own(_)));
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
