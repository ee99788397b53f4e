//! The real `retarget` binary: exit codes and the `inspect` output contract.

use std::process::Command;

const BVH: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Spine\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\nMOTION\nFrames: 3\nFrame Time: 0.0333333\n0 90 0 0 0 0 1 2 3\n0 90 1 0 0 0 1 2 3\n0 90 2 0 0 0 1 2 3\n";

fn retarget(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_retarget")).args(args).output().expect("run retarget");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn help_and_bad_arguments() {
    let (code, out, _) = retarget(&["--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("inspect"), "{out}");
    let (code, _, err) = retarget(&["inspect"]);
    assert_eq!(code, 1, "a usage error is 'anything else': {err}");
    let (code, _, err) = retarget(&["inspect", "x.bvh", "--up", "w"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("unknown axis"), "{err}");
}

#[test]
fn inspect_json_contract_and_overrides() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("small.bvh");
    std::fs::write(&f, BVH).expect("write");
    let path = f.to_str().expect("utf-8 path");
    let (code, out, err) = retarget(&["inspect", path, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("stdout is one JSON object");
    assert_eq!(v["jointCount"], 2);
    assert_eq!(v["format"], "bvh");
    assert_eq!(v["joints"][1]["name"], "Spine");
    assert_eq!(v["joints"][1]["parent"], "Hips");
    assert_eq!(v["joints"][1]["depth"], 1);
    assert_eq!(v["clips"][0]["frames"], 3);
    assert_eq!(v["up"]["axis"], "+y");
    let (code, out, _) = retarget(&["inspect", path, "--json", "--up", "z", "--unit", "cm"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["up"]["axis"], "+z");
    assert_eq!(v["up"]["source"], "user");
    assert_eq!(v["units"]["unit"], "cm");
    assert_eq!(v["units"]["source"], "user");
    let (code, out, _) = retarget(&["inspect", path]);
    assert_eq!(code, 0);
    assert!(out.contains("Joint tree:") && out.contains("    Spine"), "{out}");
}

#[test]
fn broken_input_exits_2_naming_the_file() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("bad.glb");
    std::fs::write(&f, b"\x89PNG\r\n\x1a\n").expect("write");
    let (code, out, err) = retarget(&["inspect", f.to_str().expect("path"), "--json"]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert!(err.contains("bad.glb") && err.contains("PNG"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
