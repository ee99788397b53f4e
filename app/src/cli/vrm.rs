//! `retarget vrm`: write a character as a VRM 1.0 avatar (the humanoid table from its joint map,
//! the meta the user gives, the rest pose brought to VRM's T-pose facing +Z).

use std::{io::Write, path::PathBuf};

use clap::Args;
use retarget_core::avatar::{self, VrmMeta};

use super::{EXIT_OK, EXIT_OTHER, fail, fail_job};
use crate::job;

/// `retarget vrm`.
#[derive(Args, Debug)]
pub struct VrmArgs {
    /// The character (GLB, glTF, VRM 0.x/1.0, FBX, BVH).
    #[arg(long)]
    pub target: PathBuf,
    /// The VRM file to write.
    #[arg(long, value_name = "OUT.vrm")]
    pub out: PathBuf,
    /// Meta fields as `key=value,key=value` (may be repeated): title, author (several with `;`),
    /// version, copyright, contact, reference, license (a licence URL beside VRM's own),
    /// avatarPermission, commercialUsage, creditNotation, modification, allowRedistribution and
    /// the allow…Usage flags. Unset fields take VRM's most restrictive choice.
    #[arg(long, value_name = "KEY=VALUE,...")]
    pub meta: Vec<String>,
    /// Mapping file for the character: `.map.json`, a Unity `.ht`, a Godot `.tres`, or a VRM file
    /// whose own humanoid table names the joints (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
}

/// Splits `key=value,key=value` pairs; a piece without `=` belongs to the value before it (a
/// title with a comma).
pub fn parse_meta(specs: &[String], meta: &mut VrmMeta) -> Result<Vec<&'static str>, String> {
    let mut pairs: Vec<(String, String)> = Vec::new();
    for spec in specs {
        for piece in spec.split(',') {
            match piece.split_once('=') {
                Some((k, v)) => pairs.push((k.trim().to_string(), v.trim().to_string())),
                None => match pairs.last_mut() {
                    Some(last) => {
                        last.1.push(',');
                        last.1.push_str(piece);
                    }
                    None if piece.trim().is_empty() => {}
                    None => return Err(format!("--meta: {piece:?} is not key=value")),
                },
            }
        }
    }
    let mut set = Vec::new();
    for (k, v) in &pairs {
        meta.set(k, v).map_err(|e| format!("--meta: {e}"))?;
        if let Some(known) = avatar::META_KEYS.iter().find(|m| m.eq_ignore_ascii_case(k)) {
            set.push(*known);
        }
    }
    Ok(set)
}

/// `vrm`: load and map the character, write the avatar, print what was written.
pub(super) fn run(a: &VrmArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let mut meta = VrmMeta {
        name: a.target.file_stem().map_or_else(|| "avatar".into(), |s| s.to_string_lossy().into_owned()),
        ..VrmMeta::default()
    };
    let given = match parse_meta(&a.meta, &mut meta) {
        Ok(g) => g,
        Err(msg) => return fail(err, EXIT_OTHER, msg),
    };
    let (im, map) = match job::load_mapped(&a.target, a.target_map.as_deref()) {
        Ok(x) => x,
        Err(e) => return fail_job(err, e),
    };
    let written = match avatar::export_vrm(&im, &map, &meta) {
        Ok(w) => w,
        Err(e) => return fail(err, EXIT_OTHER, format!("{}: {e}", a.target.display())),
    };
    for w in &written.warnings {
        let _ = writeln!(err, "warning: {}: {w}", a.target.display());
    }
    if let Err(e) = crate::save::write_atomic(&a.out, &written.bytes) {
        return fail(err, EXIT_OTHER, format!("{}: cannot write: {e}", a.out.display()));
    }
    if !given.contains(&"author") {
        let _ = writeln!(err, "warning: no author given (--meta author=…); the avatar names its author \"unknown\"");
    }
    let bones = (0..retarget_core::mapping::HUMANOID.len()).filter(|&b| map.get(b).is_some()).count();
    let _ = writeln!(
        out,
        "{}: VRM 1.0 avatar \"{}\", {bones} humanoid bones, T-pose facing +Z",
        a.out.display(),
        meta.name
    );
    EXIT_OK
}
