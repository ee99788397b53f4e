//! Work split into pieces (`par::Parallel`) gives what the serial path gives, whatever order the
//! pieces run in: a BVH read in runs of rows, a transfer baked (foot plants too) in runs of
//! frames. Errors and warnings are the serial reader's, word for word.

use std::fmt::Write as _;

use retarget_core::{
    behavior::synth::{self, Spec},
    canonical,
    io::bvh,
    mapping::{JointMap, auto_map},
    par::{Parallel, Serial},
    retarget::{self, RetargetOptions, Retargeter},
};

/// Runs the pieces last to first, as threads that finish in any order might.
struct Backwards(usize);

impl Parallel for Backwards {
    fn width(&self) -> usize {
        self.0
    }

    fn run(&self, n: usize, piece: &(dyn Fn(usize) + Sync)) {
        for i in (0..n).rev() {
            piece(i);
        }
    }
}

/// A three-joint BVH of `frames` rows (about 50 bytes each) whose root turns through several
/// full turns, its angle wrapped at ±180°, so the rotations read change hemisphere all along
/// the file, at the joins between runs among them (within a run the reader keeps them in one).
fn spinning(frames: usize) -> String {
    let mut s = String::from(
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
         \tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\
         \t\tJOINT Head\n\t\t{\n\t\t\tOFFSET 0 20 0\n\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\
         \t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 10 0\n\t\t\t}\n\t\t}\n\t}\n}\nMOTION\n",
    );
    let _ = writeln!(s, "Frames: {frames}\nFrame Time: 0.008333");
    for f in 0..frames {
        let t = f as f32 / frames as f32;
        let _ = writeln!(
            s,
            "{:.4} 90 {:.4} {:.3} {:.3} {:.3} {:.3} 5 {:.3} 0 {:.3} 1",
            t * 100.0,
            t * 50.0,
            (t * 37.0).sin() * 20.0,
            (t * 23.0).cos() * 15.0,
            // Wrapped to ±180° as exporters write it: each wrap flips the quaternion read.
            (t * 2000.0 + 180.0).rem_euclid(360.0) - 180.0,
            (t * 50.0).sin() * 30.0,
            t * -900.0,
            (t * 70.0).cos() * 40.0,
        );
    }
    s
}

fn poses(f: &bvh::BvhFile) -> Vec<Vec<retarget_core::Transform>> {
    let clip = f.clip.as_ref().expect("a clip");
    (0..clip.frame_count())
        .map(|k| {
            let mut p = f.skeleton.rest_local().to_vec();
            clip.sample(&f.skeleton, clip.frame_time(k), &mut p);
            p
        })
        .collect()
}

#[test]
fn a_bvh_read_in_runs_is_the_file_read_whole() {
    let text = spinning(24_000);
    assert!(text.len() > 1 << 20, "{} bytes: enough for several runs", text.len());
    let whole = bvh::parse(text.as_bytes(), "spin").expect("serial");
    for par in [Backwards(2), Backwards(3), Backwards(8)] {
        let runs = bvh::parse_on(&par, text.as_bytes(), "spin").expect("in runs");
        assert_eq!(runs.warnings, whole.warnings);
        assert_eq!(poses(&runs), poses(&whole), "width {}", par.0);
    }
    // The keys as stored, not only as sampled (slerp would hide a sign): every run's rotations
    // are joined in the hemisphere of the run before, as the serial reader keeps them frame to
    // frame, and the root's turns do change hemisphere across the file.
    let keys = |f: &bvh::BvhFile| -> Vec<Vec<[f32; 4]>> {
        let clip = f.clip.as_ref().expect("a clip");
        clip.tracks()
            .iter()
            .filter_map(|t| t.rotation.as_ref())
            .map(|r| (0..r.times().len()).map(|k| r.key_value(k).to_array()).collect())
            .collect()
    };
    let serial = keys(&whole);
    let root = &serial[0];
    assert!(root.windows(2).all(|w| glam::Vec4::from(w[0]).dot(glam::Vec4::from(w[1])) > 0.0));
    assert!(root.iter().any(|q| q[3] < 0.0) && root.iter().any(|q| q[3] > 0.0), "crosses hemispheres");
    assert_eq!(keys(&bvh::parse_on(&Backwards(8), text.as_bytes(), "spin").expect("in runs")), serial);
}

#[test]
fn a_bad_row_or_a_wrong_count_reads_as_the_serial_reader_says() {
    let text = spinning(20_000);
    let lines: Vec<&str> = text.lines().collect();
    let header = lines.iter().position(|l| l.starts_with("Frame Time")).expect("motion") + 1;
    let with_row = |k: usize, row: &str| {
        let mut l = lines.clone();
        l[header + k] = row;
        l.join("\n") + "\n"
    };
    let cases = [
        with_row(15_000, "1 2 3 x 5 6 7 8 9 10 11 12"),
        with_row(12_345, "1 2 3 4 5 6 7 8 9 10 11"),
        with_row(19_000, "1 2 3 4 5 6 7 8 9 10 11 inf"),
        lines[..lines.len() - 3].join("\n") + "\n",
        text.clone() + "1 2 3 4 5 6 7 8 9 10 11 12\n",
        text.replace("Frames: 20000", "Frames: 19990"),
    ];
    for (i, case) in cases.iter().enumerate() {
        let serial = bvh::parse(case.as_bytes(), "spin");
        let split = bvh::parse_on(&Backwards(4), case.as_bytes(), "spin");
        match (&serial, &split) {
            (Err(a), Err(b)) => assert_eq!(a, b, "case {i}"),
            (Ok(a), Ok(b)) => {
                assert_eq!(a.warnings, b.warnings, "case {i}");
                assert!(!a.warnings.is_empty(), "case {i} warns");
                assert_eq!(poses(a), poses(b), "case {i}");
            }
            _ => panic!("case {i}: serial {:?} but in runs {:?}", serial.is_ok(), split.is_ok()),
        }
    }
}

#[test]
fn a_transfer_baked_in_runs_is_the_serial_bake() {
    let src = canonical::skeleton();
    let spec = Spec::Locomotion {
        speed: 1.3,
        turn_rate: 0.6,
        direction: synth::Direction::Forward,
        cycles: 6,
        start: true,
        stop: true,
    };
    let clip = synth::synthesize(&spec, 60.0).expect("walk").to_clip("walk").expect("clip");
    let tgt_im = retarget_core::behavior::demo::character().expect("demo");
    let tgt = &tgt_im.skeleton;
    let sm = JointMap::from_report(&auto_map(&src));
    let tm = JointMap::from_report(&auto_map(tgt));
    let src_frame = retarget_core::io::detect_frame(&src, Some(&clip));
    for foot_plant in [false, true] {
        let rt = Retargeter::new(
            (&src, &src_frame, &sm),
            (tgt, &tgt_im.frame, &tm),
            RetargetOptions { foot_plant, ..RetargetOptions::default() },
        )
        .expect("retargeter");
        let serial = retarget::bake_poses_on(&Serial, &rt, (&src, &clip, &sm), (tgt, &tm));
        assert_eq!(serial, retarget::bake_poses(&rt, &src, &clip, tgt, &sm, &tm));
        assert!(serial.len() > 400, "{} frames", serial.len());
        for width in [2, 3, 7] {
            let split = retarget::bake_poses_on(&Backwards(width), &rt, (&src, &clip, &sm), (tgt, &tm));
            assert_eq!(split, serial, "foot plants {foot_plant}, width {width}");
        }
    }
}
