//! `retarget map`: guess the joint map to the canonical humanoid and print it, with confidence
//! and runner-up per bone; optionally save it as a mapping file.

use std::{io::Write, path::PathBuf};

use clap::Args;
use retarget_core::mapping::{self, presets::PresetFormat};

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
    /// Also write the map as an engine's preset: `unity` (a HumanTemplate `.ht`, for the Avatar's
    /// *Mapping > Load*), `godot` (a BoneMap `.tres`, for the retarget import option), `vrm` (the
    /// character as a VRM 1.0 avatar with this humanoid table; `retarget vrm` sets its meta) or
    /// `json` (our mapping file).
    #[arg(long, num_args = 2, value_names = ["FORMAT", "OUT"])]
    pub save_as: Option<Vec<String>>,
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
    let map = mapping::JointMap::from_report(&guess);
    let mut saves: Vec<(PresetFormat, PathBuf)> = a.save.iter().map(|p| (PresetFormat::MapJson, p.clone())).collect();
    if let Some([format, path]) = a.save_as.as_deref() {
        if format.eq_ignore_ascii_case("vrm") {
            return save_vrm(a, &imported, &map, std::path::Path::new(path), err).unwrap_or(if guess.humanoid {
                EXIT_OK
            } else {
                EXIT_NOT_HUMANOID
            });
        }
        match parse_preset(format) {
            Ok(f) => saves.push((f, PathBuf::from(path))),
            Err(msg) => return fail(err, EXIT_OTHER, msg),
        }
    }
    for (format, path) in saves {
        let name = a.file.file_stem().and_then(|s| s.to_str()).unwrap_or("character");
        let text = format.write(&imported.skeleton, &map, name);
        let missing = map.missing_required();
        if format != PresetFormat::MapJson && !missing.is_empty() {
            let names: Vec<&str> = missing.iter().map(|&b| mapping::HUMANOID[b].name).collect();
            let _ = writeln!(
                err,
                "warning: {}: the map has no {}, which the engine requires; set them before using the preset",
                path.display(),
                names.join(", ")
            );
        }
        if let Err(e) = crate::save::write_atomic(&path, text.as_bytes()) {
            return fail(err, EXIT_OTHER, format!("{}: cannot write the map: {e}", path.display()));
        }
    }
    if guess.humanoid { EXIT_OK } else { EXIT_NOT_HUMANOID }
}

/// Writes the character as a VRM 1.0 avatar with the map as its humanoid table (default meta);
/// `Some(code)` when that failed.
fn save_vrm(
    a: &MapArgs,
    imported: &retarget_core::Imported,
    map: &mapping::JointMap,
    path: &std::path::Path,
    err: &mut dyn Write,
) -> Option<i32> {
    // `map` reads a BVH's skeleton alone; an avatar needs the whole file.
    let full = match load::load_path(&a.file, &a.frame.options()) {
        Ok(i) => i,
        Err(e) => return Some(report_load_error(&e, err)),
    };
    if full.skeleton.names() != imported.skeleton.names() {
        return Some(fail(err, EXIT_OTHER, format!("{}: the file changed while it was read", a.file.display())));
    }
    let meta = retarget_core::avatar::VrmMeta {
        name: a.file.file_stem().map_or_else(|| "avatar".into(), |s| s.to_string_lossy().into_owned()),
        ..retarget_core::avatar::VrmMeta::default()
    };
    let written = match retarget_core::avatar::export_vrm(&full, map, &meta) {
        Ok(w) => w,
        Err(e) => return Some(fail(err, EXIT_OTHER, format!("{}: {e}", a.file.display()))),
    };
    for w in &written.warnings {
        let _ = writeln!(err, "warning: {}: {w}", a.file.display());
    }
    if let Err(e) = crate::save::write_atomic(path, &written.bytes) {
        return Some(fail(err, EXIT_OTHER, format!("{}: cannot write: {e}", path.display())));
    }
    None
}

/// A preset format by its CLI name.
fn parse_preset(s: &str) -> Result<PresetFormat, String> {
    [PresetFormat::UnityHt, PresetFormat::GodotTres, PresetFormat::MapJson]
        .into_iter()
        .find(|f| f.label().eq_ignore_ascii_case(s) || f.extension().eq_ignore_ascii_case(s))
        .ok_or_else(|| format!("--save-as: unknown format {s:?} (use unity, godot, vrm or json)"))
}
