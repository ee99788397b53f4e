//! `retarget behaviors`: retarget a whole behavior set (default: the built-in one) onto a
//! character, one file per clip and a summary.

use std::{io::Write, path::PathBuf};

use clap::Args;

use super::{EXIT_OK, EXIT_OTHER, fail, fail_job};
use crate::{
    behaviors::ExportFormat,
    set_export::{self, SetExportRequest},
};

/// Output format of `behaviors`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutFormat {
    /// One BVH per clip with the target's joints.
    Bvh,
    /// One GLB per clip: the target character with the clip as its animation.
    Glb,
    /// One VRM Animation (`.vrma`) per clip: plays on any VRM avatar.
    Vrma,
}

/// `retarget behaviors`.
#[derive(Args, Debug)]
pub struct BehaviorsArgs {
    /// The behavior set: a folder holding `manifest.json`, or a manifest file (default: the
    /// built-in set).
    #[arg(long, value_name = "DIR_OR_MANIFEST")]
    pub set: Option<PathBuf>,
    /// The character that receives the set (BVH, glTF, GLB, VRM, FBX).
    #[arg(long)]
    pub target: PathBuf,
    /// Output folder (created if missing); gets one file per clip and `summary.json`.
    #[arg(long, required_unless_present = "single", conflicts_with = "single")]
    pub out: Option<PathBuf>,
    /// Output format (default: bvh; with `--single`, glb).
    #[arg(long, value_enum)]
    pub format: Option<OutFormat>,
    /// Write one GLB: the character once with every clip as a named animation (its category in
    /// the animation's `extras`), as engines take a character's animation library; the summary
    /// goes beside it as `<stem>.summary.json`.
    #[arg(long, value_name = "OUT.glb")]
    pub single: Option<PathBuf>,
    /// Mapping file for the target: `.map.json`, a Unity `.ht`, a Godot `.tres`, or a VRM file whose
    /// own humanoid table names the joints (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// Process every N-th clip starting at I (0-based), e.g. `--shard 0/4`, so large libraries
    /// can be split across machines.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Skip foot-plant enforcement.
    #[arg(long)]
    pub no_footplant: bool,
}

/// Parses `I/N` with `I < N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("{s:?}: expected I/N, e.g. 0/4"))?;
    let i: usize = i.trim().parse().map_err(|_| format!("{s:?}: I is not a number"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("{s:?}: N is not a number"))?;
    if n == 0 || i >= n {
        return Err(format!("{s:?}: need 0 <= I < N"));
    }
    Ok((i, n))
}

/// `behaviors`: export the set, print one row per clip written (and an error per clip that
/// was not). Exit 1 when a clip or the summary could not be written.
pub(super) fn run(a: &BehaviorsArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let (path, format) = match (&a.single, &a.out) {
        (Some(p), _) if a.format.is_some_and(|f| f != OutFormat::Glb) => {
            return fail(err, EXIT_OTHER, format!("{}: --single writes one GLB; leave out --format", p.display()));
        }
        (Some(p), _) if !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) => {
            return fail(err, EXIT_OTHER, format!("{}: --single writes a GLB; the file must end in .glb", p.display()));
        }
        (Some(p), _) => (p, ExportFormat::Glb),
        (None, Some(dir)) => (
            dir,
            match a.format {
                Some(OutFormat::Glb) => ExportFormat::Glb,
                Some(OutFormat::Vrma) => ExportFormat::Vrma,
                Some(OutFormat::Bvh) | None => ExportFormat::Bvh,
            },
        ),
        (None, None) => return fail(err, EXIT_OTHER, "give --out FOLDER or --single OUT.glb".into()),
    };
    let req = SetExportRequest {
        set: a.set.as_deref(),
        target: &a.target,
        target_map: a.target_map.as_deref(),
        out: path,
        format,
        single: a.single.is_some(),
        shard: a.shard,
        foot_plant: !a.no_footplant,
    };
    let done = match set_export::export_set(&req) {
        Ok(d) => d,
        Err(e) => return fail_job(err, e),
    };
    let mut code = EXIT_OK;
    let _ = writeln!(out, "{:18} {:>7} {:>11} {:>11} {:>9}  file", "clip", "frames", "foot slide", "source", "arm err");
    for row in &done.clips {
        match row {
            Ok(r) => {
                let m = &r.metrics;
                let _ = writeln!(
                    out,
                    "{:18} {:>7} {:>11.4} {:>11.4} {:>8.2}°  {}",
                    r.name,
                    r.frames,
                    m.foot_slide,
                    m.source_foot_slide,
                    m.arm_direction_error_deg,
                    r.path.display()
                );
            }
            Err(msg) => code = fail(err, EXIT_OTHER, msg.clone()),
        }
    }
    if let Err(msg) = done.summary {
        return fail(err, EXIT_OTHER, msg);
    }
    code
}
