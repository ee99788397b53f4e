//! `retarget render`: render a file, or a retarget side by side with foot paths, to a PNG (no
//! window needed).

use std::{io::Write, path::PathBuf};

use clap::Args;

use super::{EXIT_OK, EXIT_OTHER, fail, fail_job};
use crate::{
    render::RenderRequest,
    render_job::{self, RenderInput},
};

/// `retarget render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The file to render (omit with --source and --target).
    pub file: Option<PathBuf>,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Side-by-side mode: the clip to transfer.
    #[arg(long, requires = "target", conflicts_with = "file")]
    pub source: Option<PathBuf>,
    /// Side-by-side mode: the character that receives it.
    #[arg(long, requires = "source")]
    pub target: Option<PathBuf>,
    /// Which clip (default: the first).
    #[arg(long)]
    pub clip: Option<String>,
    /// Frame of the clip (default 0; the rest pose when the file has no clip).
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Image size.
    #[arg(long, default_value = "960x540", value_parser = crate::render::parse_size)]
    pub size: (u32, u32),
    /// Camera.
    #[arg(long, value_enum, default_value = "three-quarter")]
    pub view: crate::render::ViewPreset,
    /// Draw only the skeleton, not the skinned meshes.
    #[arg(long)]
    pub skeleton_only: bool,
    /// A face shape to show, `NAME=WEIGHT` (weight 0 to 1; may be repeated): `aa`, `O`, `blink`,
    /// `happy`, `jawOpen`, … through the character's automatic face map (see `retarget map`).
    #[arg(long, value_name = "SHAPE=WEIGHT", value_parser = crate::render::parse_face, conflicts_with = "source")]
    pub face: Vec<(String, f32)>,
}

/// `render`: pick the input (a file, or a source and a target), render, print what was written.
pub(super) fn run(a: &RenderArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let req = RenderRequest {
        out: &a.out,
        size: a.size,
        view: a.view,
        frame: a.frame,
        skeleton_only: a.skeleton_only,
        face: &a.face,
    };
    let input = match (&a.file, &a.source, &a.target) {
        (Some(f), None, None) => RenderInput::File(f),
        (None, Some(source), Some(target)) => RenderInput::Pair { source, target },
        _ => return fail(err, EXIT_OTHER, "give a FILE, or --source and --target".into()),
    };
    match render_job::render(input, a.clip.as_deref(), &req) {
        Ok(adapter) => {
            let _ = writeln!(out, "wrote {} ({}x{}, {adapter})", a.out.display(), a.size.0, a.size.1);
            EXIT_OK
        }
        Err(e) => fail_job(err, e),
    }
}
