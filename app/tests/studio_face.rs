//! A BML performance that speaks, in the studio (egui_kittest on wgpu, lavapipe in CI): the
//! face moves in the viewport with the body, and the voice plays with the preview.

use egui_kittest::{Harness, kittest::Queryable as _};
use retarget_app::studio::{Command, Slot, StudioApp};

mod common;
use common::corpus_file;

const SCRIPT: &str = r#"<bml>
  <speech id="s"><text>Hello there, how are you today?</text></speech>
</bml>"#;

/// Godette performing `SCRIPT` in the studio, paused; `None` (skipped) without the corpus or
/// espeak-ng.
fn performing() -> Option<Harness<'static, StudioApp>> {
    let godette = corpus_file("models/vrm0-godette__Godette_vrm_v4.vrm")?;
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .wgpu()
        .build_eframe(move |_cc| StudioApp::new(&[], None));
    h.state_mut().voice.device = "null".into();
    h.run_steps(2);
    h.state_mut().session.apply(Command::OpenInto(Slot::Target, godette));
    h.run_steps(2);
    h.get_by_label("Behaviors…").click();
    h.run_steps(2);
    h.state_mut().bml_text = SCRIPT.into();
    h.state_mut().session.apply(Command::Perform(SCRIPT.into()));
    h.run_steps(2);
    if let Some(s) = h.state().session.status.as_ref().filter(|s| s.text.contains("espeak-ng is not installed")) {
        eprintln!("skipped: {}", s.text);
        return None;
    }
    assert!(h.state().session.performance.is_some(), "{:?}", h.state().session.status);
    Some(h)
}

#[test]
fn a_spoken_performance_moves_the_face_in_the_viewport_and_nothing_else() {
    let Some(mut h) = performing() else { return };
    let (frame, period) = {
        let p = h.state().session.performance.as_ref().expect("performing");
        assert!(!p.morphs.meshes.is_empty(), "the speech drives Godette's morph targets");
        for (_, n, w) in &p.morphs.meshes {
            assert_eq!(w.len(), n * p.poses.len(), "one weight set per frame");
        }
        // The frame where the face is furthest from rest.
        let at = |f: usize| -> f32 {
            p.morphs.meshes.iter().map(|(_, n, w)| w[f * n..(f + 1) * n].iter().sum::<f32>()).sum()
        };
        let f = (0..p.poses.len()).max_by(|a, b| at(*a).total_cmp(&at(*b))).expect("frames");
        assert!(at(f) > 0.5, "the mouth opens: {}", at(f));
        (f, p.period)
    };
    h.state_mut().session.apply(Command::SetPlaying(false));
    h.state_mut().session.time = frame as f32 * period;
    h.run_steps(2);
    assert!(h.state().gpu_frames > 0, "the viewport is drawn with wgpu");
    let talking = h.render().expect("render");
    // The same frame with the face's weights taken away: only the face differs.
    let head = {
        let s = &h.state().session;
        let tgt = s.target.as_ref().expect("target");
        let p = s.performance.as_ref().expect("performing");
        let head = retarget_core::mapping::bone("head").and_then(|b| tgt.map.get(b)).expect("head mapped");
        let world = retarget_app::render::world_positions(&tgt.imported, &p.poses[frame]);
        let foot = retarget_core::mapping::bone("leftFoot").and_then(|b| tgt.map.get(b)).expect("foot mapped");
        (world[head], world[foot])
    };
    h.state_mut().session.performance.as_mut().expect("performing").morphs.meshes.clear();
    h.run_steps(2);
    let still = h.render().expect("render");
    let ppp = h.ctx.pixels_per_point();
    let screen = |p: glam::Vec3| h.state().world_screen_pos(Slot::Target, p).expect("on screen");
    // Within half the character's height of the head joint (a big-headed character's eyes sit
    // well above it).
    let (head_px, foot_px) = (screen(head.0) * ppp, screen(head.1) * ppp);
    let reach = head_px.distance(foot_px) * 0.5;
    // The target's view (the status bar's frame time changes between any two frames).
    let view = h.state().slot_rect(Slot::Target).expect("drawn");
    let view = egui::Rect::from_min_max(view.min * ppp, view.max * ppp);
    let mut changed = 0;
    let mut far = 0;
    for (x, y, a) in talking.enumerate_pixels() {
        if view.contains(egui::pos2(x as f32, y as f32)) && still.get_pixel(x, y) != a {
            changed += 1;
            if egui::pos2(x as f32, y as f32).distance(head_px) > reach {
                far += 1;
            }
        }
    }
    assert!(changed > 20, "the face's shapes show in the viewport: {changed} pixels changed");
    assert_eq!(far, 0, "{far} of {changed} changed pixels are away from the head (within {reach:.0} px of it)");
}

#[test]
fn the_voice_plays_from_the_playhead_and_stops_on_pause() {
    let Some(mut h) = performing() else { return };
    let (rate, len) = {
        let v = h.state().session.performance.as_ref().and_then(|p| p.voice.as_ref()).expect("a voice");
        (v.rate, v.samples.len())
    };
    let duration = h.state().session.duration();
    assert!(
        (len as f32 / rate as f32 - duration).abs() < 0.1,
        "the voice lasts the performance: {len} samples, {duration} s"
    );
    // Playing from the middle: the device gets the second half (the null device takes it at once).
    h.state_mut().session.time = duration / 2.0;
    h.state_mut().session.apply(Command::SetPlaying(true));
    h.run_steps(1);
    let t0 = std::time::Instant::now();
    while h.state().voice.is_playing() && t0.elapsed().as_secs() < 10 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    if let Some(why) = &h.state().voice.unavailable {
        // ALSA's library (with its `null` device) comes with espeak-ng, which CI installs.
        assert!(std::env::var_os("CI").is_none(), "{why}");
        eprintln!("skipped: {why}");
        return;
    }
    let played = h.state().voice.played();
    let half = len - (duration / 2.0 * rate as f32) as usize;
    assert!(played.abs_diff(half) < rate as usize / 5, "played {played} of the {half} samples after the playhead");
    // Paused, nothing plays; muted, nothing starts.
    h.state_mut().session.apply(Command::SetPlaying(false));
    h.run_steps(1);
    assert_eq!(h.state().voice.played(), 0);
    h.get_by_label("Mute").click();
    h.state_mut().session.apply(Command::SetPlaying(true));
    h.run_steps(1);
    assert_eq!(h.state().voice.played(), 0);
}
