//! Behavior controllers on the project's demo character (issue [8]); the corpus characters are
//! checked in `tests/behavior_controllers.rs`.

use glam::{Quat, Vec3};
use retarget_core::{
    behavior::controllers::{Body, Gaze, GazeRange, HeadKind, HeadMotion, Reach, arm_reach},
    behavior::demo,
    mapping::{JointMap, auto_map},
};

fn demo_body() -> (retarget_core::Imported, JointMap, Body) {
    let im = demo::character().expect("demo");
    let map = JointMap::from_report(&auto_map(&im.skeleton));
    let body = Body::new(&im.skeleton, &im.frame, &map).expect("body");
    (im, map, body)
}

fn angle(a: Vec3, b: Vec3) -> f32 {
    a.angle_between(b).to_degrees()
}

#[test]
fn gaze_settles_on_targets_within_its_limits_and_takes_time_to_get_there() {
    let (im, _, body) = demo_body();
    let s = &im.skeleton;
    let mut scratch = body.scratch();
    let rest = s.rest_local().to_vec();
    let (origin, _) = body.gaze_ray(s, &rest, &mut scratch);
    for yaw in [-60.0f32, -25.0, 0.0, 30.0, 70.0] {
        for pitch in [-20.0f32, 0.0, 20.0] {
            let dir = Quat::from_axis_angle(body.left, -pitch.to_radians())
                * Quat::from_axis_angle(body.up, yaw.to_radians())
                * body.forward;
            let target = origin + dir * 2.0;
            let mut gaze = Gaze::new(&body, GazeRange::Spine);
            let mut pose = rest.clone();
            let mut early = None;
            for f in 0..180 {
                pose.copy_from_slice(&rest);
                gaze.apply(&body, s, target, 1.0 / 60.0, &mut pose, &mut scratch);
                if f == 5 {
                    let (o, d) = body.head_ray(s, &pose, &mut scratch);
                    early = Some(angle(d, target - o));
                }
            }
            let (o, d) = body.gaze_ray(s, &pose, &mut scratch);
            let err = angle(d, target - o);
            assert!(err < 2.0, "yaw {yaw} pitch {pitch}: gaze off by {err}°");
            if yaw.abs() >= 60.0 {
                let e = early.expect("early");
                assert!(e > 5.0, "yaw {yaw}: the head already within {e}° after 0.1 s; it should take time");
            }
            // Bone lengths never change: only rotations are touched.
            for (a, b) in pose.iter().zip(&rest) {
                assert_eq!(a.translation, b.translation);
            }
        }
    }
}

#[test]
fn nods_shakes_and_tilts_reach_their_amount() {
    let (im, _, body) = demo_body();
    let s = &im.skeleton;
    let mut scratch = body.scratch();
    let rest = s.rest_local().to_vec();
    let (_, d0) = body.gaze_ray(s, &rest, &mut scratch);
    for kind in [HeadKind::Nod, HeadKind::Shake, HeadKind::Tilt] {
        let m = HeadMotion { kind, amount: 15.0, repeats: 2.0, duration: 2.0 };
        // The peak of the first swing inside the envelope's plateau.
        let mut peak: f32 = 0.0;
        let mut pose = rest.clone();
        for f in 0..=120 {
            pose.copy_from_slice(&rest);
            m.apply(&body, s, f as f32 / 60.0, &mut pose, &mut scratch);
            let (_, d) = body.gaze_ray(s, &pose, &mut scratch);
            let up = d.dot(body.up);
            let side = d.dot(body.left);
            let a = match kind {
                HeadKind::Nod => -up.asin().to_degrees(),
                HeadKind::Shake => side.asin().to_degrees(),
                HeadKind::Tilt => angle(d, d0),
            };
            peak = peak.max(a.abs());
        }
        match kind {
            // A tilt turns about the line of sight: the gaze stays put.
            HeadKind::Tilt => assert!(peak < 1.0, "tilt moves the gaze by {peak}°"),
            _ => assert!((peak - 15.0).abs() < 1.5, "{kind:?} peak {peak}°"),
        }
        assert_eq!(m.angle(0.0), 0.0);
        assert!(m.angle(2.0).abs() < 1e-4);
    }
}

#[test]
fn reaches_put_the_hand_on_the_target_and_report_what_is_out_of_reach() {
    let (im, _, body) = demo_body();
    let s = &im.skeleton;
    let mut scratch = body.scratch();
    let rest = s.rest_local().to_vec();
    for arm in [0usize, 1] {
        let (shoulder, len) = arm_reach(&body, arm);
        let side = if arm == 0 { body.left } else { -body.left };
        for (i, elevation) in [-35.0f32, 0.0, 35.0].into_iter().enumerate() {
            let dir =
                (Quat::from_axis_angle(body.left, -elevation.to_radians()) * body.forward + side * 0.3).normalize();
            let target = shoulder + dir * 0.8 * len;
            let r = Reach { arm, target, blend_in: 0.5, hold: 1.0, blend_out: 0.5, grasp_deg: 50.0 };
            let mut pose = rest.clone();
            let mid = r.apply(&body, s, 1.0, &mut pose, &mut scratch);
            assert!(mid.reachable);
            assert_eq!(mid.weight, 1.0);
            assert!(mid.error < 0.01, "arm {arm} height {i}: hand {:.3} m from the target", mid.error);
            // Blending in: part way there.
            pose.copy_from_slice(&rest);
            let start = r.apply(&body, s, 0.2, &mut pose, &mut scratch);
            assert!(start.weight > 0.0 && start.weight < 1.0 && start.error > mid.error);
            // After it: the clip's pose again.
            pose.copy_from_slice(&rest);
            let after = r.apply(&body, s, 2.5, &mut pose, &mut scratch);
            assert_eq!(after.weight, 0.0);
            assert_eq!(pose, rest);
        }
        let far = Reach {
            arm,
            target: shoulder + body.forward * 1.5 * len,
            blend_in: 0.5,
            hold: 1.0,
            blend_out: 0.5,
            grasp_deg: 0.0,
        };
        let mut pose = rest.clone();
        let f = far.apply(&body, s, 1.0, &mut pose, &mut scratch);
        assert!(!f.reachable, "1.5 arm lengths away is reported out of reach");
        assert!(f.error > 0.4 * len);
    }
}

#[test]
fn the_battery_passes_on_the_demo_character() {
    let (im, _, body) = demo_body();
    let results = retarget_core::behavior::controllers::battery(&body, &im.skeleton, im.skeleton.rest_local());
    assert_eq!(results.len(), 4 + 2 + 8);
    for r in &results {
        assert!(r.pass, "{}: {:.3} {} (bar {})", r.name, r.value, r.unit, r.bar);
    }
}
