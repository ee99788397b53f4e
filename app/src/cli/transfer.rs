//! `retarget transfer`: retarget a clip onto another character and write BVH, GLB or VRMA.

use std::{io::Write, path::PathBuf};

use clap::Args;
use retarget_core::retarget::RootScale;

use super::{EXIT_OK, EXIT_OTHER, fail, fail_job, output_format};
use crate::transfer::{self, TransferOutcome, TransferRequest};

/// Root-translation scaling for `transfer`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RootScaleArg {
    /// Ratio of rest hip heights above the floor.
    HipHeight,
    /// Ratio of thigh + shin lengths.
    LegLength,
}

/// `retarget transfer`.
#[derive(Args, Debug)]
pub struct TransferArgs {
    /// The clip to transfer (BVH, glTF, GLB, VRM, VRMA).
    #[arg(long)]
    pub source: PathBuf,
    /// The character that receives it (BVH, glTF, GLB, VRM).
    #[arg(long)]
    pub target: PathBuf,
    /// Output file: `.bvh` (the target's joints, one frame per source frame) or `.glb` (the
    /// target character with the clip as an animation).
    #[arg(long)]
    pub out: PathBuf,
    /// Mapping file for the source: `.map.json`, a Unity `.ht`, a Godot `.tres`, or a VRM file whose
    /// own humanoid table names the joints (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub source_map: Option<PathBuf>,
    /// Mapping file for the target: `.map.json`, a Unity `.ht`, a Godot `.tres`, or a VRM file whose
    /// own humanoid table names the joints (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// Which clip of the source (default: the first).
    #[arg(long)]
    pub clip: Option<String>,
    /// Skip foot-plant enforcement.
    #[arg(long)]
    pub no_footplant: bool,
    /// How the root translation is scaled.
    #[arg(long, value_enum, default_value = "hip-height")]
    pub root_scale: RootScaleArg,
    /// Measure the transfer and write the quality metrics (with and without foot-plant
    /// enforcement, read back from the written file) as JSON; without it nothing is measured.
    #[arg(long, value_name = "REPORT.json")]
    pub report: Option<PathBuf>,
}

/// `transfer`: check the output's extension, transfer, print what was written (and, with a
/// report, the metrics), write the report.
pub(super) fn run(a: &TransferArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let Some(format) = output_format(&a.out) else {
        return fail(err, EXIT_OTHER, format!("{}: the output must end in .bvh, .glb or .vrma", a.out.display()));
    };
    let req = TransferRequest {
        source: &a.source,
        target: &a.target,
        out: &a.out,
        format,
        source_map: a.source_map.as_deref(),
        target_map: a.target_map.as_deref(),
        clip: a.clip.as_deref(),
        foot_plant: !a.no_footplant,
        root_scale: match a.root_scale {
            RootScaleArg::HipHeight => RootScale::HipHeight,
            RootScaleArg::LegLength => RootScale::LegLength,
        },
        measure: a.report.is_some(),
        exiting: true,
    };
    let t = match transfer::transfer(&req) {
        Ok(TransferOutcome::Whole(t)) => t,
        Ok(TransferOutcome::Windowed { frames, frame_rate }) => {
            let _ = writeln!(
                out,
                "wrote {} ({frames} frames at {:.2} fps, transferred in one-minute windows; metrics are not computed for clips over {} frames)",
                a.out.display(),
                frame_rate,
                crate::behaviors::LONG_CLIP_FRAMES
            );
            return EXIT_OK;
        }
        Err(e) => return fail_job(err, e),
    };
    match &t.quality {
        Some(q) => {
            let _ = writeln!(
                out,
                "wrote {} ({} frames at {:.2} fps); foot slide {:.4} leg lengths/s (source {:.4}, without foot plants {:.4}), arm direction error {:.2}°",
                a.out.display(),
                t.frames,
                t.frame_rate,
                q.with.foot_slide,
                q.with.source_foot_slide,
                q.without.foot_slide,
                q.with.arm_direction_error_deg
            );
        }
        None => {
            let _ = writeln!(
                out,
                "wrote {} ({} frames at {:.2} fps; --report R.json measures its quality)",
                a.out.display(),
                t.frames,
                t.frame_rate
            );
        }
    }
    if let Some(path) = &a.report
        && let Err(e) = crate::job::write_report(path, &transfer::report_json(&req, &t))
    {
        return fail(err, EXIT_OTHER, format!("{}: cannot write the report: {e}", path.display()));
    }
    EXIT_OK
}
