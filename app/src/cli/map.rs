//! `retarget map`: guess the joint map to the canonical humanoid and print it, with confidence
//! and runner-up per bone; optionally save it as a mapping file.

use std::{io::Write, path::PathBuf};

use clap::Args;
use retarget_core::mapping;

use super::{EXIT_NOT_HUMANOID, EXIT_OK, EXIT_OTHER, FrameArgs, fail, report_load_error, write_json};
use crate::{load, report};

/// `retarget map`.
#[derive(Args, Debug)]
pub struct MapArgs {
    /// The character or motion file.
    pub file: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the map as a mapping file (`.map.json`).
    #[arg(long, value_name = "OUT.map.json")]
    pub save: Option<PathBuf>,
    /// Unit and axis overrides.
    #[command(flatten)]
    pub frame: FrameArgs,
}

/// `map`: load, map, print the report as JSON or a table, save the mapping file. Exit
/// [`EXIT_NOT_HUMANOID`] (after printing) when the skeleton is not a humanoid.
pub(super) fn run(a: &MapArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let imported = match load::load_skeleton(&a.file, &a.frame.options()) {
        Ok(i) => i,
        Err(e) => return report_load_error(&e, err),
    };
    let guess = mapping::auto_map_imported(&imported);
    let r = if a.json {
        write_json(out, &report::map_json(&a.file, &imported, &guess))
    } else {
        write!(out, "{}", report::map_text(&a.file, &imported, &guess))
    };
    if let Err(e) = r {
        return fail(err, EXIT_OTHER, format!("cannot write the output: {e}"));
    }
    if let Some(path) = &a.save {
        let file = mapping::MapFile::new(&imported.skeleton, &mapping::JointMap::from_report(&guess));
        if let Err(e) = crate::save::write_atomic(path, file.to_json().as_bytes()) {
            return fail(err, EXIT_OTHER, format!("{}: cannot write the mapping file: {e}", path.display()));
        }
    }
    if guess.humanoid { EXIT_OK } else { EXIT_NOT_HUMANOID }
}
