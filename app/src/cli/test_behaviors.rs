//! `retarget test-behaviors`: run the behavior battery (gaze, nod, shake, reaches, walking) on a
//! character and print each measure.

use std::{io::Write, path::PathBuf};

use clap::Args;

use super::{EXIT_OK, EXIT_OTHER, fail, fail_job};
use crate::battery;

/// `retarget test-behaviors`.
#[derive(Args, Debug)]
pub struct TestBehaviorsArgs {
    /// The character (BVH, glTF, GLB, VRM, FBX).
    #[arg(long)]
    pub target: PathBuf,
    /// Mapping file for the target: `.map.json`, a Unity `.ht`, a Godot `.tres`, or a VRM file whose
    /// own humanoid table names the joints (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// Also write the measures as JSON.
    #[arg(long, value_name = "R.json")]
    pub report: Option<PathBuf>,
    /// Also render each test's measured pose, with its target, to a PNG in this folder.
    #[arg(long, value_name = "DIR")]
    pub frames: Option<PathBuf>,
}

/// `test-behaviors`: run the battery, print the table and write the report. Exit 0 when every
/// test meets its bar, 1 when one does not.
pub(super) fn run(a: &TestBehaviorsArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let results = match battery::run_battery(&a.target, a.target_map.as_deref(), a.frames.as_deref()) {
        Ok(r) => r,
        Err(e) => return fail_job(err, e),
    };
    let _ = writeln!(out, "{:40} {:>9}  {:22} result", "test", "measure", "bar");
    for r in &results {
        let _ = writeln!(
            out,
            "{:40} {:>6.*} {:3} {:22} {}",
            r.name,
            crate::behaviors::measure_decimals(r.unit),
            r.value,
            r.unit,
            r.bar,
            if r.pass { "pass" } else { "FAIL" }
        );
    }
    let passed = results.iter().filter(|r| r.pass).count();
    let _ = writeln!(out, "{passed} of {} tests pass", results.len());
    if let Some(path) = &a.report
        && let Err(e) = crate::job::write_report(path, &battery::report_json(&a.target, passed, &results))
    {
        return fail(err, EXIT_OTHER, format!("{}: cannot write the report: {e}", path.display()));
    }
    if passed == results.len() { EXIT_OK } else { EXIT_OTHER }
}
