//! FBX (issue 7, first part): every corpus FBX loads through ufbx with the labelled joints, its
//! rest pose matches the labelled bind pose, and broken FBX bytes are input errors.

use retarget_tests::{corpus, files_with, labelled_names, labels, load};
use serde_json::Value;

#[test]
fn every_fbx_loads_with_labelled_joints_and_bind_pose() {
    let Some(c) = corpus("every_fbx_loads_with_labelled_joints_and_bind_pose") else { return };
    let files = files_with(&c.join("models"), &["fbx"]);
    assert!(files.len() >= 5, "{files:?}");
    for f in &files {
        let im = load(f);
        let l = labels(f);
        if let Some(n) = l.pointer("/verify/jointCount").and_then(Value::as_u64) {
            assert_eq!(im.skeleton.len() as u64, n, "{}: joint count", f.display());
        }
        for name in labelled_names(&l) {
            assert!(im.skeleton.find(&name).is_some(), "{}: labelled joint {name:?} missing", f.display());
        }
        let rp = retarget_app::cli::rest_pose_of(&im);
        if let Some(angle) = l.pointer("/verify/armAngleBelowHorizontalDeg/bind").and_then(Value::as_f64) {
            let ours = f64::from(rp.arm_angle_below_horizontal.expect("arms found"));
            assert!((ours - angle).abs() < 6.0, "{}: arm angle {ours:.1} vs labelled {angle:.1}", f.display());
            // The kind must agree except right at the 20° boundary between T and A.
            let kind = l.pointer("/verify/restPoseBind").and_then(Value::as_str).unwrap_or("");
            if (ours - 20.0).abs() > 3.0 && matches!(kind, "T-pose" | "A-pose") {
                assert_eq!(rp.kind.label(), kind, "{}", f.display());
            }
        }
        println!("{}: {} joints, {} clips, rest {:?}", f.display(), im.skeleton.len(), im.clips.len(), rp);
    }
}

#[test]
fn broken_fbx_is_an_input_error() {
    let Some(c) = corpus("broken_fbx_is_an_input_error") else { return };
    let d = tempfile::tempdir().expect("tempdir");
    for f in ["models/mixamo-fbx-anim__BreathingIdle.fbx", "models/fyrox-ripper__ripper.fbx"] {
        let bytes = std::fs::read(c.join(f)).expect("corpus file");
        for frac in [0.5, 0.1] {
            let cut = &bytes[..(bytes.len() as f64 * frac) as usize];
            let p = d.path().join("cut.fbx");
            std::fs::write(&p, cut).expect("write");
            let r = retarget_app::load::load_path(&p, &retarget_app::load::LoadOptions::default());
            let Err(e) = r else { panic!("{f} cut to {frac} loaded") };
            assert!(e.to_string().contains("cut.fbx"), "{e}");
        }
    }
}
