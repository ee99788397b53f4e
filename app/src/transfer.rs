//! `retarget transfer` as a job: one clip of a source file moved onto a target character and
//! written as BVH, GLB or VRMA, and, when asked for (`measure`, for `--report`), its quality metrics
//! with and without foot-plant enforcement, read back from what was written.
//! Takes over [`LONG_CLIP_FRAMES`] going to BVH are baked in windows and streamed to the file
//! instead, without metrics.

use std::path::Path;

use retarget_core::{
    Clip, Format, Imported,
    mapping::JointMap,
    metrics::{self, Metrics},
    par::Parallel as _,
    retarget::{self, RetargetOptions, Retargeter, RootScale},
};
use serde_json::json;

use crate::{
    behaviors::{ExportFormat, LONG_CLIP_FRAMES},
    cores::Cores,
    job::{self, JobError},
    load::{self, LoadOptions},
};

/// What to transfer, and how.
#[derive(Clone, Copy, Debug)]
pub struct TransferRequest<'a> {
    /// The file holding the clip.
    pub source: &'a Path,
    /// The character that receives it.
    pub target: &'a Path,
    /// The output file.
    pub out: &'a Path,
    /// What the output file is.
    pub format: ExportFormat,
    /// Mapping file for the source (`None`: the automatic map).
    pub source_map: Option<&'a Path>,
    /// Mapping file for the target (`None`: the automatic map).
    pub target_map: Option<&'a Path>,
    /// Which clip of the source (`None`: the first).
    pub clip: Option<&'a str>,
    /// Enforce foot plants.
    pub foot_plant: bool,
    /// How the root translation is scaled.
    pub root_scale: RootScale,
    /// Measure the transfer (a second one without foot plants, both read back from what was
    /// written): only when a report asks for it, since it costs more than the transfer.
    pub measure: bool,
    /// The process exits once the transfer is done (the CLI): the job's memory (thousands of
    /// allocations, half a millisecond to hand back for a 2 MB clip) is left to the system.
    pub exiting: bool,
}

/// A clip transferred whole, with its metrics.
#[derive(Clone, Debug)]
pub struct WholeTransfer {
    /// The clip's name.
    pub clip: String,
    /// Frames written.
    pub frames: usize,
    /// Frames per second written.
    pub frame_rate: f32,
    /// Scale applied to the root translation.
    pub root_scale: f32,
    /// Scale applied to strides.
    pub stride_scale: f32,
    /// Its quality, when it was asked for.
    pub quality: Option<Measured>,
}

/// The quality of a transfer.
#[derive(Clone, Debug)]
pub struct Measured {
    /// Quality as written (with foot-plant enforcement when it was asked for).
    pub with: Metrics,
    /// Quality without foot-plant enforcement.
    pub without: Metrics,
    /// What the figures were read from (the written file, re-imported, unless it could not be).
    pub measured_on: String,
}

/// What a transfer wrote.
#[derive(Clone, Debug)]
pub enum TransferOutcome {
    /// The clip was baked whole and its metrics computed.
    Whole(Box<WholeTransfer>),
    /// A long take streamed to BVH in one-minute windows; no metrics.
    Windowed {
        /// Frames written.
        frames: usize,
        /// Frames per second of the source clip.
        frame_rate: f32,
    },
}

/// Loads both files, maps them, transfers the clip and writes `req.out` (atomically).
///
/// # Errors
/// [`JobError::Input`] when a file (or mapping file) cannot be read or is malformed;
/// [`JobError::Other`] when there is no such clip, a character is not a humanoid, the
/// retargeter cannot be built or the output cannot be written.
pub fn transfer(req: &TransferRequest<'_>) -> Result<TransferOutcome, JobError> {
    // A process that ends with the job maps both files (see `LoadOptions::mapped`).
    let cores = Cores::detect();
    let opts = LoadOptions { mapped: req.exiting, threads: cores.width(), ..LoadOptions::default() };
    // Both files at once. The target's own motion plays no part (its skeleton, rest and axes
    // do), so a BVH target is read as `map` reads it: the hierarchy and the frames the axis
    // detection samples.
    let (src, tgt) = cores.join(
        || {
            let src = load::load_path(req.source, &opts)?;
            let sm = job::joint_map(&src, req.source, req.source_map);
            Ok::<_, JobError>((src, sm))
        },
        || {
            let tgt = load::load_skeleton(req.target, &opts)?;
            let tm = job::joint_map(&tgt, req.target, req.target_map);
            Ok::<_, JobError>((tgt, tm))
        },
    );
    let ((src, sm), (tgt, tm)) = (src?, tgt?);
    let clip = match req.clip {
        Some(name) => src.clips.iter().find(|c| c.name() == name),
        None => src.clips.first(),
    };
    let Some(clip) = clip else {
        let names: Vec<&str> = src.clips.iter().map(|c| c.name()).collect();
        let what = req.clip.map_or_else(
            || "has no animation".to_string(),
            |n| format!("has no clip {n:?} (clips: {})", names.join(", ")),
        );
        return Err(JobError::Other(format!("{}: {what}", req.source.display())));
    };
    let (sm, tm) = (sm?, tm?);
    let root_scale = req.root_scale;
    let build = |foot_plant: bool| {
        Retargeter::new(
            (&src.skeleton, &src.frame, &sm),
            (&tgt.skeleton, &tgt.frame, &tm),
            RetargetOptions { root_scale, foot_plant },
        )
    };
    let rt = build(req.foot_plant).map_err(|e| {
        JobError::Other(format!("cannot retarget {} onto {}: {e}", req.source.display(), req.target.display()))
    })?;
    if req.format == ExportFormat::Bvh && clip.frame_count() > LONG_CLIP_FRAMES {
        return transfer_long(req.out, &rt, &src, &sm, clip, &tgt, &tm);
    }
    let poses = retarget::bake_poses_on(&cores, &rt, (&src.skeleton, clip, &sm), (&tgt.skeleton, &tm));
    let period = clip.frame_period();
    let baked = || {
        retarget::poses_to_clip(clip.name(), period, &tgt.skeleton, &poses)
            .map_err(|e| JobError::Other(format!("cannot build the output clip: {e}")))
    };
    let cannot_write = |e: std::io::Error| JobError::Other(format!("{}: cannot write: {e}", req.out.display()));
    // A BVH is written from the poses, without the clip they make, its frames on every core and
    // written as they are ready; the other formats are made whole, then written.
    let parts = match req.format {
        ExportFormat::Bvh => {
            crate::bvh_out::write(req.out, &tgt.skeleton, &poses, period, req.measure, &cores).map_err(cannot_write)?
        }
        ExportFormat::Glb | ExportFormat::Vrma => {
            let bytes = if req.format == ExportFormat::Glb {
                retarget_core::io::gltf::export_glb(&tgt, &[&baked()?])
                    .map_err(|e| JobError::Other(format!("cannot write the GLB: {e}")))?
            } else {
                retarget_core::avatar::export_vrma(&tgt, &tm, &[&baked()?])
                    .map_err(|e| JobError::Other(format!("cannot write the VRMA: {e}")))?
            };
            crate::save::write_output(req.out, &[&bytes]).map_err(cannot_write)?;
            vec![bytes]
        }
    };
    let quality = req.measure.then(|| {
        let bytes = parts.concat();
        measure(req, (&src, &sm, clip), (&tgt, &tm), (&rt, &poses), &bytes)
    });
    let r = Ok(TransferOutcome::Whole(Box::new(WholeTransfer {
        clip: clip.name().to_string(),
        frames: poses.len(),
        frame_rate: 1.0 / period,
        root_scale: rt.root_scale(),
        stride_scale: rt.stride_scale(),
        quality,
    })));
    if req.exiting {
        // The system takes the memory back at once when the process ends.
        std::mem::forget((src, tgt, sm, tm, rt, poses, parts));
    }
    r
}

/// The quality of a whole transfer, read from `bytes` as written, and of the same transfer
/// without foot plants.
fn measure(
    req: &TransferRequest<'_>,
    (src, sm, clip): (&retarget_core::Imported, &retarget_core::mapping::JointMap, &retarget_core::Clip),
    (tgt, tm): (&retarget_core::Imported, &retarget_core::mapping::JointMap),
    (rt, poses): (&Retargeter, &[Vec<retarget_core::Transform>]),
    bytes: &[u8],
) -> Measured {
    let root_scale = req.root_scale;
    let build = |foot_plant: bool| {
        Retargeter::new(
            (&src.skeleton, &src.frame, sm),
            (&tgt.skeleton, &tgt.frame, tm),
            RetargetOptions { root_scale, foot_plant },
        )
    };
    // The figures are read from what was written, re-imported in its own frame, as any reader of
    // the file would see it; the transfer without foot plants is measured the same way, from
    // its BVH. Where a file cannot be read back, the poses in memory stand in (and say so).
    let options = RetargetOptions { root_scale, foot_plant: req.foot_plant };
    let source = (&src.skeleton, &src.frame, sm);
    let format = match req.format {
        ExportFormat::Bvh => Format::Bvh,
        ExportFormat::Glb => Format::Glb,
        ExportFormat::Vrma => Format::Vrma,
    };
    let mut measured_on = "the written file, re-imported".to_string();
    // A BVH holds no axes: it is read in the target's, as it was written, facing the way the
    // transfer took the target to face (its zero pose need not be the character's rest).
    let mut written_axes = retarget::facing_from_map(&tgt.skeleton, &tgt.frame, tm);
    written_axes.forward_source = retarget_core::frame::Provenance::User;
    let axes = (format == Format::Bvh).then_some(&written_axes);
    let read_back = if format == Format::Vrma {
        // A VRMA holds the humanoid alone, not the character's whole skeleton.
        Err("a VRMA holds only the humanoid bones, not the character's skeleton".to_string())
    } else {
        metrics::evaluate_file(bytes, format, source, clip, (&tgt.skeleton, tm), axes, options)
            .map_err(|e| format!("the written file could not be read back: {e}"))
    };
    let with = read_back.unwrap_or_else(|e| {
        measured_on = format!("the poses in memory ({e})");
        metrics::evaluate(rt, &src.skeleton, clip, sm, &tgt.skeleton, poses, tm)
    });
    let without = match build(false) {
        Ok(rt0) => {
            let p0 = retarget::bake_poses(&rt0, &src.skeleton, clip, &tgt.skeleton, sm, tm);
            retarget::poses_to_clip(clip.name(), clip.frame_period(), &tgt.skeleton, &p0)
                .map_err(|e| e.to_string())
                .and_then(|c| {
                    let b = retarget_core::io::bvh::write(&tgt.skeleton, Some(&c), None).into_bytes();
                    let o = RetargetOptions { foot_plant: false, ..options };
                    metrics::evaluate_file(&b, Format::Bvh, source, clip, (&tgt.skeleton, tm), Some(&written_axes), o)
                })
                .unwrap_or_else(|_| metrics::evaluate(&rt0, &src.skeleton, clip, sm, &tgt.skeleton, &p0, tm))
        }
        Err(_) => with,
    };
    Measured { with, without, measured_on }
}

/// The transfer of a long clip to BVH: windowed bake (one-minute windows, two-second margins
/// for foot plants) streamed into the output file; the whole-clip metrics are not computed.
fn transfer_long(
    out: &Path,
    rt: &Retargeter,
    src: &Imported,
    sm: &JointMap,
    clip: &Clip,
    tgt: &Imported,
    tm: &JointMap,
) -> Result<TransferOutcome, JobError> {
    let frames = clip.frame_count();
    crate::behaviors::write_bvh_windowed(rt, &src.skeleton, sm, clip, &tgt.skeleton, tm, out)
        .map_err(|e| JobError::Other(format!("{}: cannot write: {e}", out.display())))?;
    Ok(TransferOutcome::Windowed { frames, frame_rate: clip.frame_rate() })
}

/// The `--report` object of a whole transfer.
#[must_use]
pub fn report_json(req: &TransferRequest<'_>, t: &WholeTransfer) -> serde_json::Value {
    json!({
        "source": req.source.display().to_string(),
        "target": req.target.display().to_string(),
        "clip": t.clip,
        "frames": t.frames,
        "frameRate": t.frame_rate,
        "rootScale": t.root_scale,
        "strideScale": t.stride_scale,
        "footPlant": req.foot_plant,
        "metrics": t.quality.as_ref().map(|q| q.with),
        "measuredOn": t.quality.as_ref().map(|q| q.measured_on.clone()),
        "withoutFootPlant": t.quality.as_ref().map(|q| q.without),
    })
}
