//! What a clip is, guessed from its motion alone (for a library without a manifest): its
//! category and the parameters a manifest gives ([`Params`]: travel speed and turn rate).
//!
//! The clip is taken to world space (metres, Y up) and measured in leg lengths, so the guess
//! follows the body, not the file's units, axes or joint names:
//! - **locomotion**: the feet stride (the left foot swings to and fro against the right, in
//!   the hips' heading frame: walking in place counts), or the hips travel upright (at least a
//!   quarter of a leg length per second along their path, or turn at 30°/s or more) while the
//!   feet take steps (two or more lift-offs between plants, both feet together);
//! - **idle**: neither the hands (in the hips' heading frame) nor the feet (on the floor) move
//!   more than a fifth of a leg from where they are on average, and the hips stay within a
//!   third of a leg;
//! - **head**: as idle for the hands and feet, while the head turns against the chest at 20°/s
//!   or more on average (nods, shakes, tilts; an idle's look around is slower);
//! - **gesture**: the feet stay (no steps, within a fifth of a leg) and a hand moves;
//! - **other**: anything else (jumps, dances, falls, fights), and any clip under half a second.

use glam::{Quat, Vec3};

use super::set::{Category, Params};
use crate::{
    frame::CoordinateFrame,
    mapping::{JointMap, bone},
    motion::Clip,
    retarget::{footplant::detect_contacts, world_fk, world_from_model},
    skeleton::Skeleton,
};

/// What [`describe`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Description {
    /// The guessed category.
    pub category: Category,
    /// Speed (m/s, along the hips' path) and turn rate (degrees/s, positive turns left).
    pub params: Params,
    /// Steps taken: lift-offs between plants, both feet together.
    pub steps: usize,
}

/// Most frames measured: a longer clip is sampled evenly.
const MAX_SAMPLES: usize = 3_000;

/// Guesses what `clip` is. Without mapped hips, legs and feet it is `Other` with no params.
#[must_use]
pub fn describe(skeleton: &Skeleton, frame: &CoordinateFrame, map: &JointMap, clip: &Clip) -> Description {
    let other = Description { category: Category::Other, params: Params::default(), steps: 0 };
    let get = |name: &str| bone(name).and_then(|b| map.get(b));
    let (Some(hips), Some(lf), Some(rf), Some(lu), Some(ru)) =
        (get("hips"), get("leftFoot"), get("rightFoot"), get("leftUpperLeg"), get("rightUpperLeg"))
    else {
        return other;
    };
    let frames = clip.frame_count();
    if frames < 2 {
        return other;
    }
    let stride = frames.div_ceil(MAX_SAMPLES).max(1);
    let dt = clip.frame_period() * stride as f32;
    let (rot, scale) = (world_from_model(frame), frame.metres_per_unit);
    let n = skeleton.len();
    let (mut r, mut p, mut s) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
    world_fk(skeleton, skeleton.rest_local(), rot, scale, &mut r, &mut p, &mut s);
    let leg = (0.5 * (p[hips].distance(p[lf]) + p[hips].distance(p[rf]))).max(1e-4);
    // A handless arm is followed to its forearm.
    let hands = [get("leftHand").or(get("leftLowerArm")), get("rightHand").or(get("rightLowerArm"))];
    let head = get("head");
    let torso = ["upperChest", "chest", "spine"].iter().find_map(|b| get(b)).unwrap_or(hips);
    let mut local = skeleton.rest_local().to_vec();
    let mut hip_path = Vec::new();
    let mut feet: [Vec<Vec3>; 2] = [Vec::new(), Vec::new()];
    // The hands in the hips' heading frame; the head's turn against the chest.
    let mut limbs: Vec<Vec<Vec3>> = vec![Vec::new(); 2];
    let mut head_turn = Vec::new();
    // The left foot against the right in the hips' heading frame: a stride swings it to and fro.
    let mut strides = Vec::new();
    let mut yaws = Vec::new();
    for f in (0..frames).step_by(stride) {
        clip.sample(skeleton, clip.frame_time(f), &mut local);
        world_fk(skeleton, &local, rot, scale, &mut r, &mut p, &mut s);
        let left = p[lu] - p[ru];
        let forward = Vec3::new(left.z, 0.0, -left.x).normalize_or(Vec3::Z);
        let yaw = forward.x.atan2(forward.z);
        yaws.push(yaw);
        let to_body = Quat::from_rotation_y(-yaw);
        hip_path.push(p[hips]);
        strides.push(to_body * (p[lf] - p[rf]) / leg);
        feet[0].push(p[lf]);
        feet[1].push(p[rf]);
        for (k, j) in hands.into_iter().enumerate() {
            if let Some(j) = j {
                limbs[k].push(to_body * (p[j] - p[hips]) / leg);
            }
        }
        if let Some(h) = head {
            head_turn.push(r[torso].inverse() * r[h]);
        }
    }
    let duration = dt * (hip_path.len() - 1) as f32;
    let path: f32 = hip_path.windows(2).map(|w| Vec3::new(w[1].x - w[0].x, 0.0, w[1].z - w[0].z).length()).sum();
    // The path at a tenth of a second, so sway and bob do not count as travel.
    let every = ((0.1 / dt).round() as usize).max(1);
    let coarse: Vec<Vec3> = hip_path.iter().step_by(every).copied().collect();
    let travel: f32 = coarse.windows(2).map(|w| Vec3::new(w[1].x - w[0].x, 0.0, w[1].z - w[0].z).length()).sum();
    let travel = travel.min(path);
    let mut turned = 0.0f32;
    for w in yaws.windows(2) {
        let mut d = w[1] - w[0];
        d = (d + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
        turned += d;
    }
    let turn_rate = (turned / duration.max(1e-3)).to_degrees();
    let speed = travel / duration.max(1e-3);
    let steps: usize = feet
        .iter()
        .map(|path| {
            let c = detect_contacts(path, leg, dt);
            c.windows(2).filter(|w| w[0] && !w[1]).count()
        })
        .sum();
    let spread = |track: &[Vec3]| -> f32 {
        if track.is_empty() {
            return 0.0;
        }
        let mean = track.iter().copied().sum::<Vec3>() / track.len() as f32;
        track.iter().map(|q| q.distance(mean)).fold(0.0, f32::max)
    };
    let hand_move = spread(&limbs[0]).max(spread(&limbs[1]));
    // The feet on the floor (horizontally: a crouch lifts no foot).
    let flat = |track: &[Vec3]| -> Vec<Vec3> { track.iter().map(|q| Vec3::new(q.x, 0.0, q.z) / leg).collect() };
    let foot_move = spread(&flat(&feet[0])).max(spread(&flat(&feet[1])));
    let hips_move = spread(&hip_path) / leg;
    let head_speed =
        head_turn.windows(2).map(|w| w[0].angle_between(w[1])).sum::<f32>().to_degrees() / duration.max(1e-3);

    // The hips keep their height (a fall or a jump travels without walking).
    let mut heights: Vec<f32> = hip_path.iter().map(|q| q.y / leg).collect();
    heights.sort_by(f32::total_cmp);
    let upright = heights.last().zip(heights.first()).is_some_and(|(hi, lo)| hi - lo <= 0.35);
    // Forward, the feet pass each other; sideways (a strafe) they only come together and part,
    // as in a jumping jack, so two strides and travel are asked for.
    let travels = speed / leg >= 0.25 && upright;
    let gait = swings(&strides.iter().map(|d| d.z).collect::<Vec<_>>(), true, 1)
        || (travels && swings(&strides.iter().map(|d| d.x).collect::<Vec<_>>(), false, 4));
    let walks = gait || ((speed / leg >= 0.25 || turn_rate.abs() >= 30.0) && steps >= 2 && upright);
    // Under half a second there is no step, gesture or idle to tell.
    let category = if duration < 0.5 {
        Category::Other
    } else if walks {
        Category::Locomotion
    } else if hand_move <= 0.2 && foot_move <= 0.2 && hips_move <= 0.33 {
        if head_speed >= 20.0 { Category::Head } else { Category::Idle }
    } else if steps == 0 && foot_move <= 0.2 && hand_move > 0.2 {
        Category::Gesture
    } else {
        Category::Other
    };
    let params = Params { speed: Some(speed), turn_rate: Some(turn_rate) };
    Description { category, params, steps }
}

/// Whether a foot-to-foot offset (in leg lengths) swings to and fro as strides do, in place or
/// not: over a range of at least 0.3 of a leg (`passing`: from one foot ahead to the other, about
/// as far each way), crossing its middle `strides` times or more (a game pack's loop is often a
/// single cycle, which may start mid-stride) with a tenth of a leg of hysteresis.
fn swings(d: &[f32], passing: bool, strides: usize) -> bool {
    let (lo, hi) = d.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    // Passing feet reach as far ahead as behind (at least a third as far): a step out and back
    // (a punch, a lunge) does not.
    let even = lo < -0.15 && hi > 0.15 && (-lo).min(hi) >= 0.3 * (-lo).max(hi);
    let wide = hi - lo >= 0.3; // false for an empty or non-finite track
    if !wide || (passing && !even) {
        return false;
    }
    let mid = 0.5 * (lo + hi);
    let mut side = 0i8;
    let mut crossings = 0;
    for &v in d {
        let now = if v > mid + 0.05 {
            1
        } else if v < mid - 0.05 {
            -1
        } else {
            continue;
        };
        if side != 0 && now != side {
            crossings += 1;
        }
        side = now;
    }
    crossings >= strides
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{behavior::set, behavior::synth, canonical, mapping};

    /// The built-in set's clips, synthesised on the canonical skeleton, are guessed as their
    /// manifest says (reaches are gestures: the guess has no reach category); speed and turn
    /// rate follow the specs.
    #[test]
    fn the_built_in_clips_are_guessed_as_their_manifest_says() {
        let text = include_str!("../../../assets/behaviors/default/manifest.json");
        let manifest = set::parse(text.as_bytes()).expect("manifest");
        let skeleton = canonical::skeleton();
        let imported = crate::Imported::from_motion(skeleton.clone(), Vec::new());
        let map = JointMap::from_report(&mapping::auto_map_imported(&imported));
        let frame = &imported.frame;
        let mut wrong = Vec::new();
        for e in &manifest.clips {
            let set::Source::Synth(spec) = e.source() else { continue };
            let clip = synth::synthesize(spec, manifest.frame_rate).expect("synth").to_clip(&e.name).expect("clip");
            let d = describe(&skeleton, frame, &map, &clip);
            let want = if e.category == Category::Reach { Category::Gesture } else { e.category };
            if d.category != want {
                wrong.push(format!(
                    "{}: {:?}, guessed {:?} ({:?}, {} steps)",
                    e.name, e.category, d.category, d.params, d.steps
                ));
            }
            let (speed, turn) = e.speed_and_turn();
            if e.category == Category::Locomotion && !e.name.contains("start") && !e.name.contains("stop") {
                let got = d.params.speed.unwrap_or(0.0);
                assert!((got - speed).abs() <= 0.2 * speed, "{}: speed {got}, spec {speed}", e.name);
                let rate = d.params.turn_rate.unwrap_or(0.0);
                assert!((rate - turn).abs() <= 5.0 + 0.1 * turn.abs(), "{}: turn {rate}, spec {turn}", e.name);
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    }

    /// A walk and a jog held in place (the hips' travel removed, as game packs ship them) are
    /// still locomotion, with no speed.
    #[test]
    fn a_walk_in_place_is_locomotion() {
        use crate::motion::{Interpolation, JointTrack, Track};
        let skeleton = canonical::skeleton();
        let imported = crate::Imported::from_motion(skeleton.clone(), Vec::new());
        let map = JointMap::from_report(&mapping::auto_map_imported(&imported));
        let hips = map.get(bone("hips").expect("bone")).expect("hips");
        for speed in [1.3, 2.4] {
            let spec: synth::Spec =
                serde_json::from_str(&format!("{{\"kind\": \"locomotion\", \"speed\": {speed}}}")).expect("spec");
            let clip = synth::synthesize(&spec, 60.0).expect("synth").to_clip("walk").expect("clip");
            let tracks: Vec<JointTrack> = clip
                .tracks()
                .iter()
                .map(|t| {
                    let mut t = t.clone();
                    if t.joint == hips
                        && let Some(tr) = &t.translation
                    {
                        let values: Vec<glam::Vec3> = (0..tr.value_count())
                            .map(|i| {
                                let v = tr.value(i);
                                glam::Vec3::new(0.0, v.y, 0.0)
                            })
                            .collect();
                        t.translation =
                            Some(Track::new(tr.times().to_vec(), values, Interpolation::Linear).expect("track"));
                    }
                    t
                })
                .collect();
            let still = crate::Clip::new("in place", clip.frame_rate(), tracks, skeleton.len()).expect("clip");
            let d = describe(&skeleton, &imported.frame, &map, &still);
            assert_eq!(d.category, Category::Locomotion, "{speed} m/s in place: {d:?}");
            assert!(d.params.speed.unwrap_or(1.0) < 0.1, "{d:?}");
        }
    }
}
