#![allow(clippy::unwrap_used, clippy::needless_range_loop)] // Test helpers may unwrap: a failure is a test failure.
//! The built-in behavior set's motion requirements (issue [6/6]), checked on every clip of
//! `assets/behaviors/default/manifest.json` as sampled from the clip itself:
//! planted feet do not move, no foot below the floor, limb lengths constant, bounded jerk,
//! cycles loop without a jump, turning clips turn at their stated rate, travel at their speed.

use glam::{Mat4, Vec3};
use retarget_core::{
    behavior::set::{self, Category, Source},
    behavior::synth::{self, Spec},
    canonical,
    math::{Transform, quat_angle},
    pose::local_to_model,
};

struct Sampled {
    name: String,
    spec: Spec,
    category: Category,
    contacts: [Vec<bool>; 2],
    positions: Vec<Vec<Vec3>>,
    locals: Vec<Vec<Transform>>,
    period: f32,
    unreachable: usize,
}

fn default_set() -> Vec<Sampled> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/behaviors/default/manifest.json");
    let manifest = set::parse(&std::fs::read(path).unwrap()).unwrap();
    let skeleton = canonical::skeleton();
    manifest
        .clips
        .iter()
        .map(|e| {
            let Source::Synth(spec) = e.source() else { panic!("{}: the default set is synthesised", e.name) };
            let s = synth::synthesize(spec, manifest.frame_rate).unwrap();
            let clip = s.to_clip(&e.name).unwrap();
            assert_eq!(clip.frame_count(), s.poses.len(), "{}", e.name);
            let mut local = skeleton.rest_local().to_vec();
            let mut model = vec![Mat4::IDENTITY; skeleton.len()];
            let (mut positions, mut locals) = (Vec::new(), Vec::new());
            for f in 0..clip.frame_count() {
                clip.sample(&skeleton, clip.frame_time(f), &mut local);
                local_to_model(&skeleton, &local, &mut model);
                positions.push(model.iter().map(|m| m.w_axis.truncate()).collect());
                locals.push(local.clone());
            }
            Sampled {
                name: e.name.clone(),
                spec: *spec,
                category: e.category,
                contacts: s.contacts,
                positions,
                locals,
                period: clip.frame_period(),
                unreachable: s.unreachable,
            }
        })
        .collect()
}

fn joint(n: &str) -> usize {
    canonical::skeleton().find(n).unwrap()
}

#[test]
fn about_twenty_clips_of_every_kind() {
    let set = default_set();
    assert!((18..=26).contains(&set.len()), "{} clips", set.len());
    for c in [Category::Locomotion, Category::Idle, Category::Gesture, Category::Head, Category::Reach] {
        assert!(set.iter().any(|s| s.category == c), "no {c:?} clip");
    }
    for s in &set {
        assert_eq!(s.unreachable, 0, "{}: a planted foot or a hand goal was out of reach", s.name);
    }
}

#[test]
fn planted_feet_do_not_slide_and_stay_above_the_floor() {
    let balls = [joint("leftToes"), joint("rightToes")];
    let feet = ["leftFoot", "leftToes", "leftToesEnd", "rightFoot", "rightToes", "rightToesEnd"].map(joint);
    for s in default_set() {
        let mut planted_frames = 0;
        for side in 0..2 {
            for f in 1..s.positions.len() {
                if s.contacts[side][f] && s.contacts[side][f - 1] {
                    planted_frames += 1;
                    let d = s.positions[f][balls[side]].distance(s.positions[f - 1][balls[side]]);
                    assert!(d < 1e-3, "{}: planted foot {side} moved {:.2} mm at frame {f}", s.name, d * 1e3);
                }
            }
        }
        assert!(planted_frames > s.positions.len() / 2, "{}: feet are hardly ever planted", s.name);
        for (f, p) in s.positions.iter().enumerate() {
            for &j in &feet {
                assert!(p[j].y > -1e-3, "{}: joint {j} below the floor ({:.3} m) at frame {f}", s.name, p[j].y);
            }
        }
    }
}

#[test]
fn limb_lengths_are_constant() {
    let skeleton = canonical::skeleton();
    let rest = skeleton.rest_positions();
    for s in default_set() {
        for p in &s.positions {
            for j in 1..skeleton.len() {
                let Some(par) = skeleton.parent(j) else { continue };
                let want = rest[j].distance(rest[par]);
                let got = p[j].distance(p[par]);
                assert!((got - want).abs() < 1e-4, "{}: bone {} is {got} m, rest {want} m", s.name, skeleton.name(j));
            }
        }
    }
}

/// Largest jerk (m/s³) of the end effectors and the pelvis, as the 99th percentile over frames.
fn jerk_p99(s: &Sampled) -> f32 {
    let js = ["hips", "head", "leftHand", "rightHand", "leftFoot", "rightFoot"].map(joint);
    let dt3 = s.period.powi(3);
    let mut all = Vec::new();
    for f in 3..s.positions.len() {
        for &j in &js {
            let p = |k: usize| s.positions[k][j];
            let d3 = p(f) - 3.0 * p(f - 1) + 3.0 * p(f - 2) - p(f - 3);
            all.push(d3.length() / dt3);
        }
    }
    all.sort_by(f32::total_cmp);
    all[all.len() * 99 / 100]
}

#[test]
fn motion_is_smooth() {
    // The corpus' mocap walks (scaled to 1.75 m) have a 99th-percentile jerk of 650 to over
    // 10 000 m/s³ on these joints (`cargo run --example jerk`), most of it capture noise. The
    // limit sits below the smoother of them and grows with speed squared (a swing foot covers
    // a longer stride in less time); a one-frame pop of 1 cm at
    // 60 Hz alone exceeds 2000 m/s³.
    for s in default_set() {
        let (speed, _) = s.spec.speed_and_turn();
        let limit = 800.0 + 250.0 * speed * speed;
        let j = jerk_p99(&s);
        println!("{:16} jerk p99 {j:7.1} m/s³ (limit {limit})", s.name);
        assert!(j < limit, "{}: jerk {j} m/s³", s.name);
    }
}

#[test]
fn cycles_loop_without_a_jump() {
    let hips = joint("hips");
    for s in default_set() {
        let looping = match s.spec {
            Spec::Locomotion { start, stop, .. } => !start && !stop,
            _ => true,
        };
        if !looping {
            continue;
        }
        let (first, last) = (&s.locals[0], &s.locals[s.locals.len() - 1]);
        for j in 0..first.len() {
            if j == hips {
                continue;
            }
            let a = quat_angle(first[j].rotation, last[j].rotation).to_degrees();
            assert!(a < 0.5, "{}: joint {j} differs by {a:.2}° between the last and the first frame", s.name);
        }
        let dy = (first[hips].translation.y - last[hips].translation.y).abs();
        assert!(dy < 1e-3, "{}: pelvis height jumps {dy} m at the loop", s.name);
    }
}

fn heading(t: &Transform) -> f32 {
    let f = t.rotation * Vec3::Z;
    f.x.atan2(f.z)
}

#[test]
fn locomotion_travels_and_turns_at_its_stated_rate() {
    let hips = joint("hips");
    for s in default_set() {
        let Spec::Locomotion { speed, turn_rate, start, stop, .. } = s.spec else { continue };
        let n = s.locals.len();
        let duration = (n - 1) as f32 * s.period;
        let (a, b) = (&s.locals[0][hips], &s.locals[n - 1][hips]);
        if !start && !stop {
            let mut turned = heading(b) - heading(a);
            while turned > std::f32::consts::PI {
                turned -= std::f32::consts::TAU;
            }
            while turned < -std::f32::consts::PI {
                turned += std::f32::consts::TAU;
            }
            let want = (turn_rate * duration).to_radians();
            // Unwrapped comparison over less than a half turn.
            assert!(
                (turned - want).abs() < 0.03 + 0.03 * want.abs(),
                "{}: turned {:.1}°, stated {:.1}°",
                s.name,
                turned.to_degrees(),
                want.to_degrees()
            );
            // Path length along the way.
            let mut path = 0.0;
            for f in 1..n {
                let d = s.locals[f][hips].translation - s.locals[f - 1][hips].translation;
                path += Vec3::new(d.x, 0.0, d.z).length();
            }
            let v = path / duration;
            assert!((v - speed).abs() < 0.08 * speed, "{}: travels at {v:.2} m/s, stated {speed}", s.name);
        } else {
            // Starts and stops: standing at one end, moving at the other.
            let d = b.translation - a.translation;
            assert!(Vec3::new(d.x, 0.0, d.z).length() > speed * 0.8, "{}: hardly moves", s.name);
            let (still, moving) = if start { (0, n - 1) } else { (n - 1, 0) };
            let step = |f: usize, g: usize| s.positions[f][hips].distance(s.positions[g][hips]) / s.period;
            let v_still = if start { step(still + 1, still) } else { step(still, still - 1) };
            let v_moving = if start { step(moving, moving - 1) } else { step(moving + 1, moving) };
            assert!(v_still < 0.05, "{}: not standing at its standing end ({v_still} m/s)", s.name);
            assert!(v_moving > speed * 0.5, "{}: not moving at its moving end ({v_moving} m/s)", s.name);
        }
    }
}
