//! `retarget inspect`: print a file's joint tree, units, axes, rest pose, skins, meshes, clips
//! and warnings.

use std::{io::Write, path::PathBuf};

use clap::Args;

use super::{EXIT_OK, EXIT_OTHER, FrameArgs, fail, report_load_error, write_json};
use crate::{load, report};

/// `retarget inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The file to inspect.
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Unit and axis overrides.
    #[command(flatten)]
    pub frame: FrameArgs,
}

/// `inspect`: load, print the report as JSON or text.
pub(super) fn run(a: &InspectArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let imported = match load::load_path(&a.file, &a.frame.options()) {
        Ok(i) => i,
        Err(e) => return report_load_error(&e, err),
    };
    let r = if a.json {
        write_json(out, &report::inspect_json(&a.file, &imported))
    } else {
        write!(out, "{}", report::inspect_text(&a.file, &imported))
    };
    match r {
        Ok(()) => EXIT_OK,
        Err(e) => fail(err, EXIT_OTHER, format!("cannot write the output: {e}")),
    }
}
