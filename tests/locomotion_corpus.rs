//! Acceptance (issue [8], behaviors): the locomotion controller on corpus characters of different
//! rigs. The default set's walking clips are retargeted onto each character and cut into step
//! cycles; the walker goes 3 m ahead and stops, then to a point 2 m away to the side and back to
//! where it started. It must stop within 5 cm of the last point with a foot slide at most 1.2x
//! that of the clips it blended, measured the same way (contacts found on the motion itself).
//! The retargeted clips, foot plants enforced, slide almost not at all (0.0007-0.0019 leg lengths
//! per second with the turning clips), and the walks less (0.0000-0.0005).

use glam::Vec3;
use retarget_app::behaviors::{Mapped, load_set, transfer_set};
use retarget_core::{
    behavior::locomotion::{self, Gait, Rig, Walk},
    behavior::set::Category,
    mapping::{self, JointMap},
    retarget::RetargetOptions,
};
use retarget_tests::{corpus, humanoid_files, load};

/// IK tolerance allowed above 1.2x the clips' slide, as in every slide bar of the project (leg
/// lengths per second; under a millimetre per second for a person). All ten walks here meet
/// 1.2x without it (printed).
const SLIDE_ALLOWANCE: f32 = 1e-3;

#[test]
fn walks_to_a_point_and_stops_on_corpus_characters() {
    let Some(c) = corpus("walks_to_a_point_and_stops_on_corpus_characters") else { return };
    let set = load_set(None).unwrap_or_else(|e| panic!("default set: {e}"));
    let which: Vec<usize> = (0..set.clips.len())
        .filter(|&i| set.clips[i].category == Category::Locomotion || set.clips[i].name == "idle")
        .collect();
    let mut failures = Vec::new();
    let (mut walks, mut strict) = (0usize, 0usize);
    for name in [
        "mixamo-xbot__Xbot.glb",
        "ue4-mannequin__SK_Mannequin.FBX",
        "vrm0-godette__Godette_vrm_v4.vrm",
        "rocketbox-biped__UbiqRobotRocketbox.fbx",
        "gdquest-mannequiny__mannequiny.glb",
    ] {
        let imported = load(&c.join("models").join(name));
        let map = JointMap::from_report(&mapping::auto_map_imported(&imported));
        let target = Mapped { map, imported: std::sync::Arc::new(imported) };
        let (s, m) = (&target.imported.skeleton, &target.map);
        let rig = Rig::new(s, &target.imported.frame, m).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut gaits = Vec::new();
        let mut standing = s.rest_local().to_vec();
        for (t, &i) in transfer_set(&set, &which, &target, RetargetOptions::default()).into_iter().zip(&which) {
            let t = t.unwrap_or_else(|e| panic!("{name}: {e}"));
            if set.clips[i].name == "idle" {
                t.clip.sample(s, 0.0, &mut standing);
                continue;
            }
            match Gait::new(&rig, s, m, &t.name, &t.clip) {
                Ok(g) => gaits.push(g),
                Err(e) => println!("{name}: {e}"),
            }
        }
        let names: Vec<String> = gaits
            .iter()
            .map(|g| {
                format!(
                    "{} {:.2} m/s {:.0}°/s ({:.2} m in {:.2} s)",
                    g.name,
                    g.speed,
                    g.turn_rate.to_degrees(),
                    g.stride,
                    g.period
                )
            })
            .collect();
        println!("{name}: gaits {}", names.join(", "));
        let ahead = |d: f32, side: f32| {
            let h = rig.rest_heading();
            let f = Vec3::new(h.sin(), 0.0, h.cos());
            let l = Vec3::new(f.z, 0.0, -f.x);
            f * d + l * side
        };
        let start = locomotion::walk(
            &rig,
            s,
            m,
            &gaits,
            &standing,
            &Walk { waypoints: vec![Vec3::ZERO], speed: 1.0, fps: 60.0 },
        )
        .map(|r| r.end)
        .unwrap_or_default();
        for (what, waypoints, speed) in [
            ("3 m ahead", vec![start + ahead(3.0, 0.0)], 1.3),
            ("2 m away and back", vec![start + ahead(2.0, 1.0), start], 1.0),
        ] {
            let r = locomotion::walk(&rig, s, m, &gaits, &standing, &Walk { waypoints, speed, fps: 60.0 })
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            println!(
                "  {what}: {} frames, stopped {:.1} cm from the point, foot slide {:.4} (clips {:.4}: {})",
                r.poses.len(),
                r.stop_error * 100.0,
                r.foot_slide,
                r.clips_foot_slide,
                r.blended.join(", ")
            );
            if r.stop_error > 0.05 {
                failures.push(format!("{name} {what}: stopped {:.1} cm away", r.stop_error * 100.0));
            }
            walks += 1;
            if r.foot_slide <= 1.2 * r.clips_foot_slide {
                strict += 1;
            }
            if r.foot_slide > 1.2 * r.clips_foot_slide + SLIDE_ALLOWANCE {
                failures.push(format!("{name} {what}: slide {:.4} > 1.2 x {:.4}", r.foot_slide, r.clips_foot_slide));
            }
            if r.blended.is_empty() {
                failures.push(format!("{name} {what}: blended no clip"));
            }
        }
    }
    println!("{strict} of {walks} walks slide at most 1.2x the clips they blend");
    assert!(walks == 10 && failures.is_empty(), "{failures:#?}");
}

/// The battery's walk (2 m ahead and 1 m aside and back, for an adult; in proportion for other
/// sizes) on every humanoid corpus character whose legs and feet are mapped, from 3.6 cm tall
/// (an FBX whose declared unit is wrong) to giants: it stops on the point and its feet slide at
/// most 1.2x as much as the clips'.
#[test]
fn the_battery_walk_passes_on_every_character_that_can_walk() {
    let Some(c) = corpus("the_battery_walk_passes_on_every_character_that_can_walk") else { return };
    let set = load_set(None).unwrap_or_else(|e| panic!("default set: {e}"));
    let idle: Vec<usize> = (0..set.clips.len()).filter(|&i| set.clips[i].name == "idle").collect();
    let (mut walked, mut failures) = (0usize, Vec::new());
    for file in humanoid_files(&c) {
        let name = file.file_name().and_then(|n| n.to_str()).unwrap_or("?").to_string();
        let imported = load(&file);
        let report = mapping::auto_map_imported(&imported);
        let target = Mapped { map: JointMap::from_report(&report), imported: std::sync::Arc::new(imported) };
        let Some(walker) = retarget_app::behaviors::walker(&set, &target) else {
            println!("{name:<60} cannot walk (legs unmapped, or no clip makes a step cycle on it)");
            continue;
        };
        let s = &target.imported.skeleton;
        let mut standing = s.rest_local().to_vec();
        if let Some(Ok(t)) = transfer_set(&set, &idle, &target, RetargetOptions::default()).into_iter().next() {
            t.clip.sample(s, 0.0, &mut standing);
        }
        walked += 1;
        for r in retarget_app::behaviors::walk_tests(&walker, s, &standing) {
            println!("{name:<60} {:<40} {:.4} {} ({})", r.name, r.value, r.unit, r.bar);
            if !r.pass {
                failures.push(format!("{name}: {} {:.4} {} (bar {})", r.name, r.value, r.unit, r.bar));
            }
        }
    }
    assert!(walked >= 30, "only {walked} characters walked");
    assert!(failures.is_empty(), "{failures:#?}");
}
