//! Euler angles for BVH channels: the decomposition the writer uses, with a fast `atan2`.

use glam::Quat;

/// Euler angles (degrees) for a rotation in the given channel order, such that applying the
/// channel rotations left to right reproduces `q`. Orders are the 6 Tait–Bryan permutations.
///
/// The decomposition is glam's (`Quat::to_euler`, static frame) written out for these orders,
/// with [`atan2`] in place of libm's: the writer spends a third of its time here.
#[must_use]
pub fn euler_degrees(q: Quat, order: [u8; 3]) -> [f32; 3] {
    // glam's axis order and parity for each of our channel orders (i: first channel).
    let (i, even) = match order {
        [0, 1, 2] => (0, true),
        [0, 2, 1] => (0, false),
        [1, 2, 0] => (1, true),
        [1, 0, 2] => (1, false),
        [2, 0, 1] => (2, true),
        _ => (2, false),
    };
    let (j, k) = if even { ((i + 1) % 3, (i + 2) % 3) } else { ((i + 2) % 3, (i + 1) % 3) };
    let m = glam::Mat3::from_quat(q);
    let at = |c: usize, r: usize| m.col(c)[r];
    let cy = (at(i, i) * at(i, i) + at(j, i) * at(j, i)).sqrt();
    let (x, y, z) = if cy > 16.0 * f32::EPSILON {
        (atan2(at(k, j), at(k, k)), atan2(-at(k, i), cy), atan2(at(j, i), at(i, i)))
    } else {
        (atan2(-at(j, k), at(j, j)), atan2(-at(k, i), cy), 0.0)
    };
    let s = if even { -1.0 } else { 1.0 };
    [(s * x).to_degrees(), (s * y).to_degrees(), (s * z).to_degrees()]
}

/// `atan2(y, x)` in radians, within an ulp of libm's (3e-7): Cephes' `atanf` (range reduction to
/// |t| ≤ tan(π/8) and a degree-9 odd polynomial) and the quadrant from the signs.
#[must_use]
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    if x == 0.0 {
        return if y > 0.0 {
            FRAC_PI_2
        } else if y < 0.0 {
            -FRAC_PI_2
        } else {
            0.0
        };
    }
    let t = (y / x).abs();
    let (base, r) = if t > 2.414_213_6 {
        (FRAC_PI_2, -1.0 / t)
    } else if t > 0.414_213_57 {
        (FRAC_PI_4, (t - 1.0) / (t + 1.0))
    } else {
        (0.0, t)
    };
    let z = r * r;
    let a = base + ((((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * r + r);
    // `a` is atan(|y/x|) in [0, π/2]; put it in the quadrant of (x, y).
    match (x > 0.0, y >= 0.0) {
        (true, true) => a,
        (true, false) => -a,
        (false, true) => PI - a,
        (false, false) => a - PI,
    }
}

#[cfg(test)]
mod euler_tests {
    use super::{atan2, euler_degrees};
    use glam::Quat;

    #[test]
    fn fast_atan2_and_euler_agree_with_libm_and_glam() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let mut worst = 0.0f32;
        for _ in 0..200_000 {
            let (y, x) = (next() * 3.0, next() * 3.0);
            worst = worst.max((atan2(y, x) - y.atan2(x)).abs());
        }
        for (y, x) in [(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 0.0), (-0.0, -1.0), (1e-30, 1.0)] {
            worst =
                worst.max((atan2(y, x) - f32::atan2(y, x)).abs().min((atan2(y, x).abs() - std::f32::consts::PI).abs()));
        }
        assert!(worst < 3e-7, "atan2 off by {worst} (an ulp of π is 2.4e-7)");
        // Read back as a BVH reader does: the channel rotations applied left to right.
        let axis = |a: u8| [glam::Vec3::X, glam::Vec3::Y, glam::Vec3::Z][a as usize];
        let mut worst = 0.0f32;
        for _ in 0..50_000 {
            let q = Quat::from_xyzw(next(), next(), next(), next()).normalize();
            for order in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
                let e = euler_degrees(q, order);
                if e[1].abs() > 85.0 {
                    // Near gimbal lock f32 itself loses the angles; the writer picks an order
                    // per joint that stays away from it.
                    continue;
                }
                let back = (0..3)
                    .fold(Quat::IDENTITY, |acc, c| acc * Quat::from_axis_angle(axis(order[c]), e[c].to_radians()));
                // 2·|Δq| is the angle between them, without acos's imprecision near 1.
                let d = if back.dot(q) < 0.0 { back + q } else { back - q };
                worst = worst.max((2.0 * d.length()).to_degrees());
            }
        }
        assert!(worst < 1e-3, "Euler angles read back {worst}° away");
    }
}
