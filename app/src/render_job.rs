//! `retarget render` as a job: load the file (or the source and the target, each mapped), then
//! open a headless GPU context and draw it with [`crate::render`] to a PNG.

use std::path::Path;

use retarget_core::{Clip, Imported, mapping::JointMap};

use crate::{
    job::{self, JobError},
    load::{self, LoadOptions},
    render::RenderRequest,
};

/// What `retarget render` draws.
#[derive(Clone, Copy, Debug)]
pub enum RenderInput<'a> {
    /// One file, at a frame of a clip (or its rest pose).
    File(&'a Path),
    /// A clip of `source` retargeted onto `target`, side by side with the feet's paths.
    Pair {
        /// The file holding the clip.
        source: &'a Path,
        /// The character that receives it.
        target: &'a Path,
    },
}

/// What was loaded for a render (a pair keeps the source's path for its error message).
enum Loaded<'a> {
    One(Box<Imported>),
    Pair(&'a Path, Box<Imported>, Box<Imported>, JointMap, JointMap),
}

/// The named clip of a file, or its first one.
fn pick_clip<'i>(im: &'i Imported, name: Option<&str>) -> Option<&'i Clip> {
    match name {
        Some(n) => im.clips.iter().find(|c| c.name() == n),
        None => im.clips.first(),
    }
}

/// Loads the input (so unreadable input is an input error whatever the GPU situation), opens a
/// headless GPU context and renders `clip` (default: the first) to `req.out`. Returns the GPU
/// adapter's description.
///
/// # Errors
/// [`JobError::Input`] when a file cannot be read or is malformed; [`JobError::Other`] when a
/// pair's character is not a humanoid, the source has no animation, there is no GPU or the
/// PNG cannot be written.
pub fn render(input: RenderInput<'_>, clip: Option<&str>, req: &RenderRequest<'_>) -> Result<String, JobError> {
    let opts = LoadOptions::default();
    let loaded = match input {
        RenderInput::File(f) => Loaded::One(Box::new(load::load_path(f, &opts)?)),
        RenderInput::Pair { source, target } => {
            let src = load::load_path(source, &opts)?;
            let tgt = load::load_path(target, &opts)?;
            let sm = job::joint_map(&src, source, None)?;
            let tm = job::joint_map(&tgt, target, None)?;
            Loaded::Pair(source, Box::new(src), Box::new(tgt), sm, tm)
        }
    };
    let ctx = retarget_renderer::RenderContext::headless().map_err(|e| JobError::Other(e.to_string()))?;
    let result = match &loaded {
        Loaded::One(im) => crate::render::render_file(&ctx, im, pick_clip(im, clip), req),
        Loaded::Pair(source, src, tgt, sm, tm) => match pick_clip(src, clip) {
            Some(clip) => crate::render::render_pair(&ctx, src, sm, tgt, tm, clip, req),
            None => Err(format!("{}: has no animation to transfer", source.display())),
        },
    };
    result.map_err(JobError::Other)?;
    Ok(ctx.adapter)
}
