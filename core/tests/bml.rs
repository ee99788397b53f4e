//! BML (issue [8], point 2): valid scripts schedule their sync points where they should (checked
//! in frames at 30 fps), and each kind of invalid script is refused with its line, column and
//! reason.

use retarget_core::bml::{self, Kind, Target};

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
