//! Long clips are transferred in windows (bounded memory); the result must match the whole-clip
//! bake: exactly when one window covers the clip, and closely (no jumps at window edges) when
//! many do.

use retarget_core::{
    behavior::synth::{self, Spec},
    canonical,
    mapping::{JointMap, auto_map},
    math::Transform,
    retarget::{self, RetargetOptions, Retargeter},
};

fn angle(a: &Transform, b: &Transform) -> f32 {
    a.rotation.angle_between(b.rotation).to_degrees()
}

#[test]
fn windowed_bake_matches_the_whole_clip_bake() {
    let src = canonical::skeleton();
    let spec = Spec::Locomotion {
        speed: 1.3,
        turn_rate: 0.0,
        direction: synth::Direction::Forward,
        cycles: 8,
        start: false,
        stop: false,
    };
    let clip = synth::synthesize(&spec, 60.0).expect("walk").to_clip("walk").expect("clip");
    let tgt_im = retarget_core::behavior::demo::character().expect("demo");
    let tgt = &tgt_im.skeleton;
    let sm = JointMap::from_report(&auto_map(&src));
    let tm = JointMap::from_report(&auto_map(tgt));
    let src_frame = retarget_core::io::detect_frame(&src, Some(&clip));
    let rt = Retargeter::new((&src, &src_frame, &sm), (tgt, &tgt_im.frame, &tm), RetargetOptions::default())
        .expect("retargeter");
    let full = retarget::bake_poses(&rt, &src, &clip, tgt, &sm, &tm);
    let frames = clip.frame_count();
    assert!(frames > 400, "{frames} frames");
    let collect = |window: usize, margin: usize| {
        let mut out: Vec<Vec<Transform>> = Vec::new();
        retarget::bake_windowed(&rt, &src, &clip, tgt, &sm, &tm, window, margin, &mut |f, pose| {
            assert_eq!(f, out.len(), "frames arrive in order");
            out.push(pose.to_vec());
            true
        });
        out
    };
    // One window: identical.
    let one = collect(frames, 0);
    assert_eq!(one.len(), frames);
    assert_eq!(one, full);
    // Two-second windows with a one-second margin: every joint within 2° of the whole bake,
    // and no jump at the window edges larger than the motion's own frame-to-frame change.
    let many = collect(120, 60);
    assert_eq!(many.len(), frames);
    let mut worst = 0.0f32;
    for (a, b) in many.iter().zip(&full) {
        for (x, y) in a.iter().zip(b) {
            worst = worst.max(angle(x, y));
        }
    }
    assert!(worst < 2.0, "windowed differs from the whole bake by up to {worst}°");
    let step =
        |p: &[Vec<Transform>], f: usize| p[f].iter().zip(&p[f - 1]).map(|(x, y)| angle(x, y)).fold(0.0, f32::max);
    let typical = (1..frames).map(|f| step(&full, f)).fold(0.0, f32::max);
    for edge in (120..frames).step_by(120) {
        let s = step(&many, edge);
        assert!(s <= typical + 0.5, "jump of {s}° at window edge {edge} (the clip's largest step is {typical}°)");
    }
}
