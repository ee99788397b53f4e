//! Unit tests of the walker: cycles cut from synthesised clips, a tiny character, stopping on
//! the point, turning.

#![allow(clippy::unwrap_used)] // Test code: a failure is a test failure.

use super::*;
use crate::{
    behavior::synth::{self, Direction, Spec},
    canonical,
    mapping::auto_map,
};

fn canonical_rig() -> (Skeleton, JointMap, Rig) {
    let s = canonical::skeleton();
    let map = JointMap::from_report(&auto_map(&s));
    let frame = crate::io::Imported::from_motion(s.clone(), Vec::new()).frame;
    let rig = Rig::new(&s, &frame, &map).unwrap();
    (s, map, rig)
}

fn walk_clip(speed: f32, turn: f32, direction: Direction, start: bool) -> Clip {
    let spec = Spec::Locomotion { speed, turn_rate: turn, direction, cycles: 3, start, stop: false };
    synth::synthesize(&spec, 60.0).unwrap().to_clip("w").unwrap()
}

#[test]
fn a_walk_is_cut_to_a_seamless_cycle_and_others_are_refused() {
    let (s, map, rig) = canonical_rig();
    let g = Gait::new(&rig, &s, &map, "walk", &walk_clip(1.3, 0.0, Direction::Forward, false)).unwrap();
    // The synthesised walk: 1.3 m/s (within 5 %), one stride per cycle.
    assert!((g.speed - 1.3).abs() < 0.065, "speed {}", g.speed);
    // The cycle wraps without a pop: phase 0 and phase 1 are the same pose.
    let (mut a, mut b) = (s.rest_local().to_vec(), s.rest_local().to_vec());
    let (oa, ra) = g.sample(0.0, &mut a);
    let (ob, rb) = g.sample(0.99999, &mut b);
    assert!(oa.distance(ob) < 1e-3 && crate::math::quat_angle(ra, rb) < 1e-3, "{oa} {ob}");
    for (x, y) in a.iter().zip(&b) {
        assert!(crate::math::quat_angle(x.rotation, y.rotation) < 1e-3);
    }
    // A turning clip is a cycle about an arc, turning at its rate.
    let t = Gait::new(&rig, &s, &map, "turn", &walk_clip(1.2, 45.0, Direction::Forward, false)).unwrap();
    assert!((t.turn_rate.to_degrees() - 45.0).abs() < 2.0, "turn rate {}°/s", t.turn_rate.to_degrees());
    assert!((t.speed - 1.2).abs() < 0.1, "speed {}", t.speed);
    assert!(g.turn_rate.abs().to_degrees() < 1.0, "a straight walk turns {}°/s", g.turn_rate.to_degrees());
    // Backward and starting clips are not walking cycles.
    for (clip, what) in [
        (walk_clip(0.9, 0.0, Direction::Backward, false), "backward"),
        (walk_clip(1.3, 0.0, Direction::Forward, true), "start"),
    ] {
        assert!(Gait::new(&rig, &s, &map, what, &clip).is_err(), "{what} accepted");
    }
}

#[test]
fn a_tiny_character_walks_without_a_panic() {
    // The canonical skeleton read as if in half-centimetres: under a centimetre tall, its
    // clips walk at a few millimetres per second, slower than any speed asked for.
    let s = canonical::skeleton();
    let map = JointMap::from_report(&auto_map(&s));
    let mut frame = crate::io::Imported::from_motion(s.clone(), Vec::new()).frame;
    frame.metres_per_unit *= 0.005;
    let rig = Rig::new(&s, &frame, &map).unwrap();
    let g = Gait::new(&rig, &s, &map, "walk", &walk_clip(1.3, 0.0, Direction::Forward, false)).unwrap();
    assert!(g.speed < 0.01, "speed {}", g.speed);
    let target = Vec3::new(0.0, 0.0, 0.01);
    let r = walk(
        &rig,
        &s,
        &map,
        std::slice::from_ref(&g),
        s.rest_local(),
        &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 },
    )
    .unwrap();
    assert!(!r.poses.is_empty());
    assert!(duration(&[g], Vec3::ZERO, 0.0, &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 }) > 0.0);
}

#[test]
fn the_walker_stops_on_the_point() {
    let (s, map, rig) = canonical_rig();
    let gaits: Vec<Gait> = [0.9, 1.3, 1.7]
        .iter()
        .map(|&v| Gait::new(&rig, &s, &map, "walk", &walk_clip(v, 0.0, Direction::Forward, false)).unwrap())
        .collect();
    let target = Vec3::new(1.0, 0.0, 3.0);
    let r =
        walk(&rig, &s, &map, &gaits, s.rest_local(), &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 }).unwrap();
    assert!(r.stop_error < 0.05, "stopped {} m away", r.stop_error);
    assert!(r.foot_slide < 0.02, "slide {}", r.foot_slide);
    let (end, _) = rig.placement(&s, r.poses.last().unwrap());
    assert!(end.distance(target) < 0.05, "{end}");
    // It takes about as long as the plan says.
    let (start, heading) = rig.placement(&s, s.rest_local());
    let d = duration(&gaits, start, heading, &Walk { waypoints: vec![target], speed: 1.3, fps: 30.0 });
    assert!((d - (r.poses.len() - 1) as f32 / 30.0).abs() < 0.05, "{d}");
}

#[test]
fn turning_blends_the_turning_clip_of_that_side() {
    let (s, map, rig) = canonical_rig();
    let mut gaits: Vec<Gait> = [0.9, 1.3]
        .iter()
        .map(|&v| Gait::new(&rig, &s, &map, "walk", &walk_clip(v, 0.0, Direction::Forward, false)).unwrap())
        .collect();
    for (name, rate) in [("left", 45.0), ("right", -45.0)] {
        gaits.push(Gait::new(&rig, &s, &map, name, &walk_clip(1.2, rate, Direction::Forward, false)).unwrap());
    }
    // Facing +Z; a point ahead and well to the right (-X): a right turn on the way.
    let target = Vec3::new(-3.0, 0.0, 2.0);
    let r =
        walk(&rig, &s, &map, &gaits, s.rest_local(), &Walk { waypoints: vec![target], speed: 1.2, fps: 30.0 }).unwrap();
    assert!(r.blended.iter().any(|n| n == "right"), "{:?}", r.blended);
    assert!(r.stop_error < 0.05, "stopped {} m away", r.stop_error);
    assert!(r.foot_slide <= 1.2 * r.clips_foot_slide + 1e-3, "slide {} vs {}", r.foot_slide, r.clips_foot_slide);
    // Straight ahead, no turning clip joins in.
    let ahead = Vec3::new(0.0, 0.0, 3.0);
    let r =
        walk(&rig, &s, &map, &gaits, s.rest_local(), &Walk { waypoints: vec![ahead], speed: 1.2, fps: 30.0 }).unwrap();
    assert!(r.blended.iter().all(|n| n == "walk"), "{:?}", r.blended);
}
