//! Foot contacts on a clip (step 1 of [`super::footplant`], and what [`crate::metrics`]
//! measures): per point low and slow, cleaned of flickers, and per foot heel and ball together.

use glam::Vec3;

/// A point's resting height over a clip: a low percentile (the 5th) of its heights, not the
/// minimum (mocap files often start with a reference frame in another place or pose).
fn resting_height(points: &[Vec3]) -> f32 {
    let mut heights: Vec<f32> = points.iter().map(|p| p.y).collect();
    heights.sort_by(f32::total_cmp);
    heights.get((heights.len() / 20).min(heights.len().saturating_sub(1))).copied().unwrap_or(0.0)
}

/// Contact flags of one point over a clip: low and slow.
///
/// `points` are world positions (Y up) per frame, `size` the leg length, `period` the frame
/// time. A point is in contact when within 6 % of `size` of its resting height (the 5th
/// percentile of its heights over the clip) and
/// moving slower than 40 % of `size` per second; runs shorter than 3 frames are dropped and gaps
/// shorter than 3 frames filled.
#[must_use]
pub fn detect_contacts(points: &[Vec3], size: f32, period: f32) -> Vec<bool> {
    let n = points.len();
    if n == 0 {
        return Vec::new();
    }
    let low = resting_height(points);
    let mut c: Vec<bool> = (0..n)
        .map(|f| {
            let a = points[f.saturating_sub(1)];
            let b = points[(f + 1).min(n - 1)];
            let dt = period * ((f + 1).min(n - 1) - f.saturating_sub(1)).max(1) as f32;
            let v = Vec3::new(b.x - a.x, 0.0, b.z - a.z).length() / dt;
            points[f].y - low < 0.06 * size && v < 0.4 * size
        })
        .collect();
    // Fill short gaps, then drop short runs.
    for (want, min_len) in [(false, 3usize), (true, 3usize)] {
        let mut f = 0;
        while f < n {
            if c[f] == want {
                let start = f;
                while f < n && c[f] == want {
                    f += 1;
                }
                let bounded = start > 0 && f < n;
                if f - start < min_len && (bounded || want) {
                    for x in c.iter_mut().take(f).skip(start) {
                        *x = !want;
                    }
                }
            } else {
                f += 1;
            }
        }
    }
    c
}

/// Contact flags of one foot's heel (ankle) and ball (toes): [`detect_contacts`] on each, and
/// then the foot as a whole. A heel still flagged "down" after the ball of the same foot has
/// lifted, while it is raised above the ground, is the end of a peel that the height band
/// still covers: with both the ball up and the heel up the foot is in the air. (A heel that is
/// down, toes raised, stays in contact.) Without a toe joint pass the ankle twice.
#[must_use]
pub fn foot_contacts(heel: &[Vec3], toes: &[Vec3], size: f32, period: f32) -> [Vec<bool>; 2] {
    let mut h = detect_contacts(heel, size, period);
    let t = detect_contacts(toes, size, period);
    let n = heel.len().min(toes.len());
    if n == 0 {
        return [h, t];
    }
    let low = resting_height(heel);
    // Whether the ball has been down during the heel's current run of contact.
    let mut ball_was_down = false;
    for f in 0..n {
        if !h[f] {
            ball_was_down = false;
            continue;
        }
        if t[f] {
            ball_was_down = true;
        } else if ball_was_down && heel[f].y - low > HEEL_RAISED * size {
            h[f] = false;
        }
    }
    [h, t]
}

/// A heel this far above its resting height (share of the leg length) is off the ground when
/// the ball of its foot is up too.
const HEEL_RAISED: f32 = 0.02;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contacts_low_and_slow_without_flicker() {
        // A foot that rests, swings for 10 frames, rests again; one noisy frame inside a rest.
        let mut pts = Vec::new();
        for f in 0..40 {
            let swing = (10..20).contains(&f);
            let x = if f < 10 {
                0.0
            } else if swing {
                (f - 10) as f32 * 0.05
            } else {
                0.5
            };
            let y = if swing {
                0.1
            } else if f == 30 {
                0.02
            } else {
                0.0
            };
            pts.push(Vec3::new(x, y, 0.0));
        }
        let c = detect_contacts(&pts, 0.9, 1.0 / 30.0);
        assert!(c[..9].iter().all(|&x| x));
        assert!(c[11..19].iter().all(|&x| !x));
        assert!(c[21..].iter().all(|&x| x), "{c:?}");
    }

    #[test]
    fn a_raised_heel_is_airborne_once_the_ball_has_lifted() {
        // Leg length 1, 60 fps. Frames 0-19 flat on the ground; 20-29 the heel peels up to 5.5 cm
        // (inside the 6 % band) about a still ball; from 30 the ball lifts and moves off while
        // the heel, still rotating up, is slow on frame 30.
        let (mut heel, mut ball) = (Vec::new(), Vec::new());
        for f in 0..60 {
            let peel = (f as f32 - 19.0).clamp(0.0, 11.0) * 0.005;
            let lift = (f as f32 - 29.0).max(0.0);
            heel.push(Vec3::new(-0.15 + lift * 0.002, 0.08 + peel + lift * lift * 0.002, 0.0));
            ball.push(Vec3::new(lift * 0.012, 0.01 + lift * lift * 0.002, 0.0));
        }
        // Ground contact later in the clip so the resting heights are the flat ones.
        for _ in 0..30 {
            heel.push(Vec3::new(1.0, 0.08, 0.0));
            ball.push(Vec3::new(1.15, 0.01, 0.0));
        }
        let [h, t] = foot_contacts(&heel, &ball, 1.0, 1.0 / 60.0);
        let plain = detect_contacts(&heel, 1.0, 1.0 / 60.0);
        assert!(t[..30].iter().all(|&x| x) && !t[30], "ball {t:?}");
        assert!(plain[30], "the height band alone keeps the raised heel down");
        assert!(h[..30].iter().all(|&x| x), "heel down while the ball is: {h:?}");
        assert!(!h[30], "heel 5.5 cm up with the ball lifted is in the air");
        assert!(h[70..].iter().all(|&x| x), "a flat foot later is down");
        // Without a toe joint (ankle passed twice) nothing changes.
        let [h2, _] = foot_contacts(&heel, &heel, 1.0, 1.0 / 60.0);
        assert_eq!(h2, plain);
    }
}
