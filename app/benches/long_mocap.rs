//! An hour of 120 Hz mocap on a 71-joint body with fingers (issues [9], [18]): generated as BVH (streamed to a file), then loaded and
//! retargeted onto the demo character by `retarget transfer`'s own code path, with the time
//! and the peak resident memory of each step. Not criterion: one run of each step takes
//! seconds, and peak memory is the point. `cargo bench -p retarget-app --bench long_mocap`
//! (`LONG_MOCAP_SECONDS` shortens the take).

use std::{io::Write as _, time::Instant};

/// Peak resident memory since the last reset, MB (Linux; 0 elsewhere).
fn peak_mb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kb| kb / 1024)
}

/// Starts a new peak-memory measurement (Linux: `/proc/self/clear_refs`).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

#[allow(clippy::expect_used, clippy::print_stdout)]
fn main() {
    // `cargo bench` passes `--bench`; a test run (`cargo test --benches`) passes nothing: do a
    // minute only there.
    let benching = std::env::args().any(|a| a == "--bench");
    let seconds: f32 = std::env::var("LONG_MOCAP_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(if benching {
        3600.0
    } else {
        60.0
    });
    let dir = tempfile::tempdir().expect("tempdir");
    let source = dir.path().join("hour.bvh");
    let target = dir.path().join("demo.glb");
    std::fs::write(&target, retarget_core::behavior::demo::glb()).expect("write demo");
    let t = Instant::now();
    let mut f = std::io::BufWriter::new(std::fs::File::create(&source).expect("create"));
    // Fingers included: 71 joints, more than the 65 of a Mixamo rig.
    let frames =
        retarget_core::behavior::synth::long::write_walk_bvh_with(seconds, 120.0, true, &mut f).expect("generate");
    f.flush().expect("flush");
    drop(f);
    let size = std::fs::metadata(&source).map_or(0, |m| m.len());
    println!(
        "generated {seconds} s at 120 Hz: {frames} frames, {} MB, in {:.1} s",
        size >> 20,
        t.elapsed().as_secs_f32()
    );

    // `map` reads the hierarchy and the few frames the axis detection samples, not the take.
    reset_peak();
    let t = Instant::now();
    let sk = retarget_app::load::load_skeleton(&source, &retarget_app::load::LoadOptions::default()).expect("skeleton");
    let report = retarget_core::mapping::auto_map_imported(&sk);
    println!(
        "map (skeleton only, streamed): {:.2} s, peak memory {} MB ({} joints, humanoid: {})",
        t.elapsed().as_secs_f32(),
        peak_mb(),
        sk.skeleton.len(),
        report.humanoid
    );
    drop(sk);

    reset_peak();
    let t = Instant::now();
    let im = retarget_app::load::load_path(&source, &retarget_app::load::LoadOptions::default()).expect("load");
    let load_s = t.elapsed().as_secs_f32();
    let load_peak = peak_mb();
    println!(
        "load: {load_s:.1} s, peak memory {load_peak} MB ({} joints, {} frames)",
        im.skeleton.len(),
        im.clips[0].frame_count()
    );
    drop(im);

    reset_peak();
    let out = dir.path().join("hour_on_demo.bvh");
    let t = Instant::now();
    let args: Vec<std::ffi::OsString> = vec![
        "retarget".into(),
        "transfer".into(),
        "--source".into(),
        source.into(),
        "--target".into(),
        target.into(),
        "--out".into(),
        out.clone().into(),
    ];
    let (mut o, mut e) = (Vec::new(), Vec::new());
    let cli =
        retarget_app::cli::parse(args, &mut o, &mut e, retarget_app::cli::Terminals::default()).expect("arguments");
    let code = retarget_app::cli::run(cli.command.as_ref().expect("subcommand"), &mut o, &mut e);
    let transfer_s = t.elapsed().as_secs_f32();
    let transfer_peak = peak_mb();
    assert_eq!(code, 0, "{}", String::from_utf8_lossy(&e));
    let out_size = std::fs::metadata(&out).map_or(0, |m| m.len());
    println!(
        "load + retarget (foot plants on) + write BVH: {transfer_s:.1} s ({:.1} µs per frame), peak memory {transfer_peak} MB, output {} MB",
        transfer_s * 1e6 / frames as f32,
        out_size >> 20
    );
    println!("{}", String::from_utf8_lossy(&o).trim());
    println!(
        "peak memory under 1 GB: load {}, transfer {}",
        if load_peak < 1024 { "yes" } else { "NO" },
        if transfer_peak < 1024 { "yes" } else { "NO" }
    );
}
