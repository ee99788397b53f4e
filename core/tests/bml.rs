//! BML (issue [8], point 2): valid scripts schedule their sync points where they should (checked
//! in frames at 30 fps), and each kind of invalid script is refused with its line, column and
//! reason.

use retarget_core::behavior::bml::{self, Kind, Target};

/// Clip lengths the scripts may name.
fn length(k: &Kind) -> Option<f32> {
    match k {
        Kind::Animation { name } if name == "wave" => Some(3.0),
        Kind::Locomotion { .. } => Some(4.0),
        _ => None,
    }
}

fn frame(t: f32) -> i32 {
    (t * 30.0).round() as i32
}

const SCRIPT: &str = r#"<bml id="greeting">
  <gaze id="g1" target="0 1.6 2" start="0"/>
  <head id="h1" lexeme="NOD" repeats="2" start="g1:ready"/>
  <animation id="a1" name="wave" start="h1:end+0.2"/>
  <reach id="r1" target="cup" hand="RIGHT" start="a1:end"/>
  <pointing id="p1" target="-1 1.4 2" start="r1:relax"/>
  <head id="h2" lexeme="SHAKE" start="1.0" end="2.5"/>
  <gaze id="g2" target="cup" influence="SPINE" end="r1:end"/>
  <locomotion id="l1" target="2 0 3" speed="1.0" start="p1:end - 0.5"/>
</bml>"#;

#[test]
fn sync_points_resolve_to_the_expected_frames() {
    let script = bml::parse(SCRIPT).expect("parses");
    assert_eq!(script.id, "greeting");
    assert_eq!(script.behaviors.len(), 8);
    assert_eq!(
        script.behaviors[3].kind,
        Kind::Reach { target: Target::Object("cup".into()), hand: Some(1), pointing: false }
    );
    let t = bml::schedule(&script, &length).expect("schedules");
    let f = |id: &str| t.iter().find(|b| b.id == id).expect("behavior").times.map(frame);
    // start ready stroke relax end
    assert_eq!(f("g1"), [0, 15, 15, 51, 60]);
    assert_eq!(f("h1"), [15, 22, 24, 44, 51]); // 2 swings: 1.2 s from g1:ready (0.5 s)
    assert_eq!(f("a1"), [57, 66, 102, 138, 147]); // 3 s clip from h1:end + 0.2 s
    assert_eq!(f("r1"), [147, 165, 165, 195, 213]);
    assert_eq!(f("p1")[0], 195);
    assert_eq!(f("h2"), [30, 39, 41, 66, 75]); // stretched between its start and end
    assert_eq!(f("g2")[4], 213);
    assert_eq!(f("g2")[0], 153);
    assert_eq!(f("l1")[0], 195 + 66 - 15); // p1 ends 2.2 s after its start, minus 0.5 s
    assert_eq!(f("l1")[4], f("l1")[0] + 120);
}

#[test]
fn a_behavior_without_constraints_starts_at_zero() {
    let script = bml::parse(r#"<bml><head id="n" lexeme="nod"/></bml>"#).expect("parses");
    let t = bml::schedule(&script, &length).expect("schedules");
    assert_eq!(t[0].times.map(frame), [0, 4, 5, 14, 18]);
}

/// Each invalid script, the line and column of the error, and words the message must contain.
#[test]
fn invalid_scripts_are_refused_with_their_place_and_reason() {
    let cases: [(&str, &str, u32, u32, &[&str]); 14] = [
        ("malformed", "<bml>\n  <gaze id=\"g\" target=\"1 2 3\">\n</bml>", 3, 1, &["gaze"]),
        ("root", "<script/>", 1, 1, &["<bml>"]),
        ("unknown element", "<bml>\n  <dance id=\"d\"/>\n</bml>", 2, 3, &["unknown behavior <dance>"]),
        (
            "unknown attribute",
            "<bml>\n <head id=\"h\" lexeme=\"NOD\" loud=\"yes\"/></bml>",
            2,
            2,
            &["no attribute \"loud\""],
        ),
        ("missing id", "<bml><head lexeme=\"NOD\"/></bml>", 1, 6, &["needs an id"]),
        (
            "duplicate id",
            "<bml><head id=\"a\" lexeme=\"NOD\"/>\n<head id=\"a\" lexeme=\"NOD\"/></bml>",
            2,
            1,
            &["used twice"],
        ),
        ("bad number", "<bml><head id=\"h\" lexeme=\"NOD\" repeats=\"many\"/></bml>", 1, 6, &["repeats=\"many\""]),
        ("bad lexeme", "<bml><head id=\"h\" lexeme=\"WINK\"/></bml>", 1, 6, &["\"WINK\"", "NOD, SHAKE or TILT"]),
        ("bad target", "<bml><gaze id=\"g\" target=\"1 2\"/></bml>", 1, 6, &["target \"1 2\""]),
        (
            "unknown reference",
            "<bml>\n<head id=\"h\" lexeme=\"NOD\" start=\"zz:end\"/></bml>",
            2,
            1,
            &["\"zz\"", "not a behavior"],
        ),
        ("bad sync", "<bml><head id=\"h\" lexeme=\"NOD\" start=\"h:middle\"/></bml>", 1, 6, &["start=\"h:middle\""]),
        (
            "circle",
            "<bml>\n<head id=\"a\" lexeme=\"NOD\" start=\"b:end\"/>\n<head id=\"b\" lexeme=\"NOD\" start=\"a:end\"/></bml>",
            2,
            1,
            &["circle"],
        ),
        ("unknown clip", "<bml>\n  <animation id=\"x\" name=\"moonwalk\"/></bml>", 2, 3, &["no clip \"moonwalk\""]),
        (
            "end before start",
            "<bml><head id=\"h\" lexeme=\"NOD\" start=\"2\" end=\"1\"/></bml>",
            1,
            6,
            &["ends", "before it starts"],
        ),
    ];
    for (what, text, line, column, needles) in cases {
        let e = bml::parse(text).and_then(|s| bml::schedule(&s, &length).map(|_| ())).expect_err(what);
        assert_eq!((e.line, e.column), (line, column), "{what}: {e}");
        for n in needles {
            assert!(e.message.contains(n), "{what}: {:?} lacks {n:?}", e.message);
        }
        assert!(e.to_string().starts_with(&format!("line {line}, column {column}: ")), "{e}");
    }
    // Constraining three sync points is refused too.
    let e = bml::parse(r#"<bml><head id="h" lexeme="NOD" start="0" ready="1" end="2"/></bml>"#)
        .and_then(|s| bml::schedule(&s, &length).map(|_| ()))
        .expect_err("three constraints");
    assert!(e.message.contains("start and end, or one sync point"), "{e}");
}

/// The demo character standing in its rest pose, with a cup on a table in front of it.
fn stage_parts() -> (retarget_core::Imported, retarget_core::behavior::controllers::Body) {
    let im = retarget_core::behavior::demo::character().expect("demo");
    let map = retarget_core::mapping::JointMap::from_report(&retarget_core::mapping::auto_map(&im.skeleton));
    let body = retarget_core::behavior::controllers::Body::new(&im.skeleton, &im.frame, &map).expect("body");
    (im, body)
}

#[test]
fn a_script_performs_on_the_character_at_its_sync_points() {
    let (im, body) = stage_parts();
    let s = &im.skeleton;
    let rest = s.rest_local().to_vec();
    let (shoulder, len) = retarget_core::behavior::controllers::arm_reach(&body, 1);
    let cup = shoulder + (body.forward - body.left * 0.3).normalize() * 0.8 * len;
    let base = |_t: f32, p: &mut [retarget_core::Transform]| p.copy_from_slice(&rest);
    let animation = |name: &str, t: f32, p: &mut [retarget_core::Transform]| {
        p.copy_from_slice(&rest);
        // A stand-in clip: the head bows 20° about the character's left over the clip.
        let head = s.find("Bip01 Head").expect("head");
        p[head].rotation *= glam::Quat::from_rotation_x(0.35 * (t / 3.0).min(1.0));
        name == "wave"
    };
    let objects = |name: &str| (name == "cup").then_some(cup);
    let stage =
        bml::Stage { body: &body, skeleton: s, base: &base, animation: &animation, objects: &objects, walker: None };
    let script = bml::parse(
        r#"<bml>
  <gaze id="g" target="cup" influence="SPINE" start="0" end="2.7"/>
  <reach id="r" target="cup" start="g:ready"/>
  <head id="n" lexeme="NOD" repeats="2" amount="0.5" start="g:end+1.5"/>
</bml>"#,
    )
    .expect("parses");
    let timed = bml::schedule(&script, &length).expect("schedules");
    let poses = bml::perform(&stage, &timed, 30.0).expect("performs");
    let times = |id: &str| timed.iter().find(|b| b.id == id).expect("id").times;
    let last = times("n")[4];
    assert_eq!(poses.len(), ((last + 0.5) * 30.0).ceil() as usize + 1);
    let mut scratch = body.scratch();
    // The gaze is on the cup from a little after `ready` until it ends.
    let at = |t: f32| &poses[(t * 30.0).round() as usize];
    let (o, d) = body.gaze_ray(s, at(times("g")[3]), &mut scratch);
    assert!(d.angle_between(cup - o).to_degrees() < 2.0, "gaze at relax");
    // The right hand (nearer the cup) is on it between the reach's ready and relax.
    for t in [times("r")[1] + 0.05, times("r")[2] + 0.5, times("r")[3] - 0.05] {
        let w = world_of(&body, s, at(t), &mut scratch);
        let hand = s.find("Bip01 R Hand").expect("hand");
        assert!(w[hand].distance(cup) < 0.01, "hand {:.3} m from the cup at {t:.2} s", w[hand].distance(cup));
    }
    // And back at its side after the reach ends.
    let w = world_of(&body, s, at(times("r")[4] + 0.1), &mut scratch);
    let hand = s.find("Bip01 R Hand").expect("hand");
    assert!(w[hand].distance(cup) > 0.2);
    // The nod (after the gaze has let go) swings the head by the amount asked for (0.5 × 30°).
    let (_, d0) = body.head_ray(s, at(times("n")[0]), &mut scratch);
    let peak = (0..20)
        .map(|k| times("n")[0] + k as f32 * (times("n")[4] - times("n")[0]) / 20.0)
        .map(|t| body.head_ray(s, at(t), &mut scratch).1.angle_between(d0).to_degrees())
        .fold(0.0f32, f32::max);
    assert!((peak - 15.0).abs() < 2.0, "nod peak {peak}°");
}

/// World positions of a pose of the demo character (metres).
fn world_of(
    _body: &retarget_core::behavior::controllers::Body,
    s: &retarget_core::Skeleton,
    pose: &[retarget_core::Transform],
    _scratch: &mut retarget_core::behavior::controllers::Scratch,
) -> Vec<glam::Vec3> {
    let n = s.len();
    let (mut r, mut p, mut sc) = (vec![glam::Quat::IDENTITY; n], vec![glam::Vec3::ZERO; n], vec![1.0; n]);
    retarget_core::retarget::world_fk(s, pose, glam::Quat::IDENTITY, 1.0, &mut r, &mut p, &mut sc);
    p
}

#[test]
fn nothing_runs_when_a_target_or_clip_is_missing_or_the_script_walks() {
    let (im, body) = stage_parts();
    let s = &im.skeleton;
    let base = |_t: f32, p: &mut [retarget_core::Transform]| p.copy_from_slice(s.rest_local());
    let animation = |name: &str, _t: f32, _p: &mut [retarget_core::Transform]| name == "wave";
    let objects = |_: &str| None;
    let stage =
        bml::Stage { body: &body, skeleton: s, base: &base, animation: &animation, objects: &objects, walker: None };
    for (text, line, needle) in [
        ("<bml>\n<gaze id=\"g\" target=\"lamp\"/></bml>", 2, "no scene object \"lamp\""),
        ("<bml>\n\n<locomotion id=\"w\" target=\"1 0 2\"/></bml>", 3, "no walking clip for this character"),
    ] {
        let timed = bml::schedule(&bml::parse(text).expect("parses"), &length).expect("schedules");
        let e = bml::perform(&stage, &timed, 30.0).expect_err(needle);
        assert_eq!(e.line, line, "{e}");
        assert!(e.message.contains(needle), "{e}");
    }
}

#[test]
fn speech_marks_place_behaviors_at_their_words() {
    let text = r#"<bml id="talk">
  <speech id="s1" start="1"><text>Hello <sync id="w1"/>there, how <sync id="w2"/>are you?<sync id="end_mark"/></text></speech>
  <gesture id="g1" lexeme="WAVE" start="s1:w1"/>
  <head id="h1" lexeme="NOD" start="s1:w2+0.1"/>
  <gaze id="z1" target="0 1.6 2" start="s1:end"/>
</bml>"#;
    let script = bml::parse(text).expect("parses");
    let Kind::Speech { text: said, marks } = &script.behaviors[0].kind else { panic!("a speech") };
    assert_eq!(said, "Hello there, how are you?");
    // Each mark at the character where the word after it starts.
    assert_eq!(marks, &vec![("w1".to_string(), 6), ("w2".to_string(), 17), ("end_mark".to_string(), 25)]);
    assert_eq!(script.behaviors[1].kind, Kind::Animation { name: "wave".into() }, "a gesture plays its clip");
    // The synthesiser said the speech in 2 s, a character every 0.08 s.
    let length = |k: &Kind| match k {
        Kind::Speech { .. } => Some(2.0),
        Kind::Animation { .. } => Some(3.0),
        _ => None,
    };
    let word_start = |_: &Kind, at: usize| Some(at as f32 * 0.08);
    let t = bml::schedule_with(&script, &length, &word_start).expect("schedules");
    let start = |id: &str| t.iter().find(|b| b.id == id).expect("behavior").times[0];
    assert!((start("g1") - (1.0 + 6.0 * 0.08)).abs() < 1e-5, "{}", start("g1"));
    assert!((start("h1") - (1.0 + 17.0 * 0.08 + 0.1)).abs() < 1e-5, "{}", start("h1"));
    assert!((start("z1") - 3.0).abs() < 1e-5, "the speech ends when it has been said");
    // Without word times (no synthesiser), a mark cannot be placed.
    let e = bml::schedule(&script, &length).expect_err("no word times");
    assert!(e.message.contains("s1:w1"), "{e}");
}

#[test]
fn bad_speech_is_refused_with_its_place() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "mark unknown",
            r#"<bml><speech id="s"><text>hi</text></speech><head id="h" lexeme="NOD" start="s:w9"/></bml>"#,
            &["no mark \"w9\""],
        ),
        (
            "mark of no speech",
            r#"<bml><head id="a" lexeme="NOD"/><head id="h" lexeme="NOD" start="a:w1"/></bml>"#,
            &["is no speech"],
        ),
        ("no text", r#"<bml><speech id="s"/></bml>"#, &["needs one <text>"]),
        ("empty text", r#"<bml><speech id="s"><text>  </text></speech></bml>"#, &["no text to say"]),
        (
            "other element in text",
            r#"<bml><speech id="s"><text>hi <b>there</b></text></speech></bml>"#,
            &["only <sync"],
        ),
        ("gesture without lexeme", r#"<bml><gesture id="g"/></bml>"#, &["needs lexeme or name"]),
        ("speech not synthesised", r#"<bml><speech id="s"><text>hi</text></speech></bml>"#, &["not synthesised"]),
    ];
    for (what, text, needles) in cases {
        let e = bml::parse(text).and_then(|s| bml::schedule(&s, &length).map(|_| ())).expect_err(what);
        for n in *needles {
            assert!(e.message.contains(n), "{what}: {:?} lacks {n:?}", e.message);
        }
    }
}

#[test]
fn face_lexemes_ease_in_and_out_at_their_sync_points() {
    let script = bml::parse(
        r#"<bml><faceLexeme id="f1" lexeme="SMILE" amount="0.8" attack="0.4" release="0.6" start="1"/>
        <face id="f2" lexeme="aa" start="f1:relax" end="f1:end+1"/></bml>"#,
    )
    .expect("parses");
    assert_eq!(script.behaviors[0].kind, Kind::Face { shape: "happy", amount: 0.8, attack: 0.4, release: 0.6 });
    let t = bml::schedule(&script, &length).expect("schedules");
    // Held for a second between the attack and the release.
    let f1 = t[0].times;
    for (got, want) in f1.iter().zip([1.0, 1.4, 1.4, 2.4, 3.0]) {
        assert!((got - want).abs() < 1e-5, "{f1:?}");
    }
    assert!((t[1].times[0] - 2.4).abs() < 1e-5 && (t[1].times[4] - 4.0).abs() < 1e-5, "{:?}", t[1].times);
    let e = bml::parse(r#"<bml><faceLexeme id="f" lexeme="GRIMACE_OF_DOOM"/></bml>"#).expect_err("unknown lexeme");
    assert!(e.message.contains("no face expression"), "{e}");
}
