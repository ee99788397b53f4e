//! Importers and exporters. Everything here takes and returns bytes; only the app touches paths.
//!
//! ```text
//! bytes --import()--> Imported { skeleton, clips, meshes, frame, rest, humanoid, warnings }
//! Imported + clips --bvh::write / gltf::export_glb--> bytes
//! ```

pub mod bvh;
mod fbx;
pub mod gltf;

use glam::Vec3;
use serde::Serialize;

use crate::{
    frame::{self, CoordinateFrame, Provenance},
    motion::Clip,
    skeleton::Skeleton,
};

pub use self::gltf::{GltfDocument, HumanoidTable, Mesh, MeshKind, Primitive, Skin, Texture};

/// File formats the importer understands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Biovision Hierarchy text.
    Bvh,
    /// glTF 2.0 JSON (`.gltf`).
    Gltf,
    /// glTF 2.0 binary (`.glb`).
    Glb,
    /// VRM avatar (a GLB with `VRM` or `VRMC_vrm`).
    Vrm,
    /// VRM animation (a GLB with `VRMC_vrm_animation`).
    Vrma,
    /// Autodesk FBX (binary or ASCII).
    Fbx,
}

impl Format {
    /// Format from a file extension (`bvh`, `gltf`, `glb`, `vrm`, `vrma`), case-insensitive.
    #[must_use]
    pub fn from_extension(ext: &str) -> Option<Self> {
        match ext.to_ascii_lowercase().as_str() {
            "bvh" => Some(Self::Bvh),
            "gltf" => Some(Self::Gltf),
            "glb" => Some(Self::Glb),
            "vrm" => Some(Self::Vrm),
            "vrma" => Some(Self::Vrma),
            "fbx" => Some(Self::Fbx),
            _ => None,
        }
    }
}

/// Why a file could not be imported. The caller adds the file name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// Zero bytes.
    #[error("the file is empty")]
    Empty,
    /// The bytes are not in any supported format.
    #[error("{0}")]
    UnknownFormat(String),
    /// BVH syntax or content error.
    #[error("{0}")]
    Bvh(#[from] bvh::BvhError),
    /// glTF structure or content error; `place` is a JSON path such as `skins[0].joints[3]`.
    #[error("{place}: {message}")]
    Gltf {
        /// Where in the document.
        place: String,
        /// What is wrong.
        message: String,
    },
}

impl ImportError {
    pub(crate) fn gltf(place: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Gltf { place: place.into(), message: message.into() }
    }
}

/// Which transforms the skeleton's rest pose was taken from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum RestSource {
    /// BVH `OFFSET`s with zero rotation.
    Offsets,
    /// glTF node transforms.
    NodeTransforms,
    /// glTF skin `inverseBindMatrices` (the node transforms hold a different pose).
    InverseBindMatrices,
}

/// How the rest pose was found.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct RestInfo {
    /// Source of the rest pose.
    pub source: RestSource,
    /// Largest joint-position difference between node transforms and bind pose, relative to height
    /// (glTF files with inverse bind matrices only).
    pub node_vs_bind_position: Option<f32>,
    /// Largest joint-rotation difference between node transforms and bind pose, degrees.
    pub node_vs_bind_degrees: Option<f32>,
}

/// Everything read from one file.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The file's format.
    pub format: Format,
    /// The validated skeleton.
    pub skeleton: Skeleton,
    /// Animation clips (BVH: one; glTF: one per animation).
    pub clips: Vec<Clip>,
    /// Units and axes (detected or from the spec).
    pub frame: CoordinateFrame,
    /// Where the rest pose came from.
    pub rest: RestInfo,
    /// Skins (glTF).
    pub skins: Vec<Skin>,
    /// Meshes (glTF).
    pub meshes: Vec<Mesh>,
    /// Encoded images (PNG/JPEG) referenced by mesh materials.
    pub textures: Vec<Texture>,
    /// The file's own humanoid bone table (VRM 0.x/1.0, VRMA).
    pub humanoid: Option<HumanoidTable>,
    /// BVH channels per joint (for inspection and export).
    pub bvh_channels: Option<Vec<Vec<bvh::Channel>>>,
    /// The glTF document, kept for writing the character back with new animations.
    pub gltf: Option<GltfDocument>,
    /// The node added as root that is no bone: the common parent of a skin's several roots, or
    /// the node that stands in as the only joint of a file without a skeleton.
    pub added_root: Option<String>,
    /// Non-fatal problems.
    pub warnings: Vec<String>,
}

/// Imports a file's bytes. `hint` is the format suggested by the file extension; the bytes decide
/// when they clearly belong to another format. `name` names clips (e.g. the file stem).
/// `resolve` loads external resources of a `.gltf` (buffers, images) by relative URI.
pub fn import(
    bytes: &[u8],
    hint: Option<Format>,
    name: &str,
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> Result<Imported, ImportError> {
    import_on(&crate::par::Serial, bytes, hint, name, resolve)
}

/// [`import`] with the work that splits (a BVH's frame lines) run as pieces of `par`; the result
/// is the same.
pub fn import_on(
    par: &dyn crate::par::Parallel,
    bytes: &[u8],
    hint: Option<Format>,
    name: &str,
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> Result<Imported, ImportError> {
    if bytes.is_empty() {
        return Err(ImportError::Empty);
    }
    let sniffed = sniff(bytes);
    let format = match (sniffed, hint) {
        (Some(Format::Glb), Some(h @ (Format::Vrm | Format::Vrma | Format::Glb))) => h,
        (Some(s), _) => s,
        (None, _) => return Err(ImportError::UnknownFormat(describe_unknown(bytes))),
    };
    let mut im = match format {
        Format::Bvh => import_bvh(par, bytes, name),
        Format::Fbx => fbx::import(bytes, name, resolve),
        _ => gltf::import(bytes, format, name, resolve),
    }?;
    size_warning(&mut im);
    Ok(im)
}

/// Sizes (metres, rest height) beyond which an import warns that its unit may be wrong.
/// Memory an importer may decode `input` bytes of a file into: 48 bytes per byte, at least
/// 256 MB and at most 1.5 GB. The FBX parser allocates within it (ufbx's allocator limit); a
/// glTF whose accessors, as its meshes use them, claim more is refused before anything is
/// decoded. A real file decodes to a few times its size (Draco's to a few tens); a header that
/// claims more is corrupt or hostile.
#[must_use]
pub(crate) fn memory_limit(input: usize) -> usize {
    input.saturating_mul(48).clamp(256 << 20, 1536 << 20)
}

const IMPLAUSIBLE_BELOW_M: f32 = 0.1;
const IMPLAUSIBLE_ABOVE_M: f32 = 10.0;

fn sniff(bytes: &[u8]) -> Option<Format> {
    if bytes.starts_with(b"glTF") {
        return Some(Format::Glb);
    }
    if bytes.starts_with(b"Kaydara FBX Binary") || bytes.windows(13).take(4096).any(|w| w == b"FBXHeaderExte") {
        return Some(Format::Fbx);
    }
    let text_start = bytes.iter().position(|b| !b.is_ascii_whitespace() && *b != 0xEF && *b != 0xBB && *b != 0xBF)?;
    let rest = &bytes[text_start..];
    if rest.first() == Some(&b'{') {
        return Some(Format::Gltf);
    }
    if rest.len() >= 9 && rest[..9].eq_ignore_ascii_case(b"HIERARCHY") {
        return Some(Format::Bvh);
    }
    None
}

fn describe_unknown(bytes: &[u8]) -> String {
    let kind = if bytes.starts_with(b"\x89PNG") {
        " (it looks like a PNG image)"
    } else if bytes.starts_with(b"\xFF\xD8\xFF") {
        " (it looks like a JPEG image)"
    } else if bytes.starts_with(b"PK\x03\x04") {
        " (it looks like a ZIP archive)"
    } else {
        ""
    };
    let head: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02X}")).collect();
    format!(
        "not a BVH, glTF, GLB, VRM, VRMA or FBX file{kind}: it starts with bytes {} (expected \"HIERARCHY\", \"{{\", \"glTF\" or an FBX header)",
        head.join(" ")
    )
}

impl Imported {
    /// A skeleton with motion made in memory (the canonical skeleton with synthesised clips),
    /// presented like an imported BVH: no meshes, units and axes detected from the poses.
    #[must_use]
    pub fn from_motion(skeleton: Skeleton, clips: Vec<Clip>) -> Self {
        let frame = detect_frame(&skeleton, clips.first());
        let channels = (0..skeleton.len())
            .map(|j| {
                use bvh::Channel::{Position, Rotation};
                if skeleton.parent(j).is_none() {
                    vec![Position(0), Position(1), Position(2), Rotation(2), Rotation(0), Rotation(1)]
                } else {
                    vec![Rotation(2), Rotation(0), Rotation(1)]
                }
            })
            .collect();
        bvh_like(skeleton, clips, frame, channels, Vec::new())
    }

    /// The rest pose classified (T, A or other) with the file's up axis.
    #[must_use]
    pub fn rest_pose(&self) -> crate::rest_pose::RestPose {
        crate::rest_pose::classify(&self.skeleton, self.frame.up.vector())
    }
}

/// A skeleton and motion without meshes, as a BVH file gives them (rest from the offsets).
fn bvh_like(
    skeleton: Skeleton,
    clips: Vec<Clip>,
    frame: CoordinateFrame,
    channels: Vec<Vec<bvh::Channel>>,
    warnings: Vec<String>,
) -> Imported {
    Imported {
        format: Format::Bvh,
        skeleton,
        clips,
        frame,
        rest: RestInfo { source: RestSource::Offsets, node_vs_bind_position: None, node_vs_bind_degrees: None },
        skins: Vec::new(),
        meshes: Vec::new(),
        textures: Vec::new(),
        humanoid: None,
        bvh_channels: Some(channels),
        gltf: None,
        added_root: None,
        warnings,
    }
}

/// A skeleton whose size in the file's declared units is far from any character's usually means
/// the unit is wrong (an exporter set to inches for a model built in metres). Motion still
/// transfers (retargeting scales by proportions); the size is said, not changed.
fn size_warning(im: &mut Imported) {
    let metres = im.frame.height * im.frame.metres_per_unit;
    if im.skeleton.len() > 2 && metres > 0.0 && !(IMPLAUSIBLE_BELOW_M..=IMPLAUSIBLE_ABOVE_M).contains(&metres) {
        im.warnings.push(format!(
            "the skeleton is {} tall by the file's declared units: its unit may be wrong",
            if metres < 0.1 { format!("{:.1} cm", metres * 100.0) } else { format!("{metres:.2} m") },
        ));
    }
}

fn import_bvh(par: &dyn crate::par::Parallel, bytes: &[u8], name: &str) -> Result<Imported, ImportError> {
    let f = bvh::parse_on(par, bytes, name)?;
    let frame = detect_frame(&f.skeleton, f.clip.as_ref());
    let mut warnings = f.warnings;
    if frame.unit == "unknown" {
        warnings.push(format!(
            "could not tell the length unit from the height ({:.3} units); assuming an adult of 1.7 m (override with --unit)",
            frame.height
        ));
    }
    Ok(bvh_like(f.skeleton, f.clip.into_iter().collect(), frame, f.channels, warnings))
}

/// The frames of a clip of `frames` frames that reading its skeleton samples: [`detect_frame`]
/// and the reference pose at quarters of the clip, and the mapping's facing at 40 even times
/// (every frame of a shorter clip); each with the frames around it, between which the sampler
/// interpolates. All a skeleton-only import needs of the motion.
#[must_use]
pub fn skeleton_rows(frames: usize) -> Vec<usize> {
    let Some(last) = frames.checked_sub(1) else { return Vec::new() };
    if frames <= 40 {
        return (0..frames).collect();
    }
    let at = (0..5).map(|k| f64::from(k) / 4.0).chain((0..40).map(|k| f64::from(k) / 39.0));
    let mut rows: Vec<usize> = at
        .flat_map(|x| {
            // The frames either side, and one more each way for the sampler's own rounding.
            let at = last as f64 * x;
            let (lo, hi) = ((at.floor() as usize).saturating_sub(1), (at.ceil() as usize + 1).min(last));
            lo..=hi
        })
        .collect();
    rows.sort_unstable();
    rows.dedup();
    rows
}

/// Why a [`RowReader`] could not hand over the frames asked for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RowError {
    /// The file ends after `frames` frame lines, at line `line` (1-based) of the file.
    Ended {
        /// Frame lines there were.
        frames: usize,
        /// The file's last line.
        line: usize,
    },
    /// Reading failed.
    Read(String),
}

/// Hands over the lines of the frames asked for (frame indices, increasing), or why it cannot.
pub type RowReader<'a> = dyn FnMut(&[usize]) -> Result<Vec<String>, RowError> + 'a;

/// A BVH's skeleton, units and axes without its motion: `header` is the file up to and including
/// its `Frame Time:` line, and `rows` hands over the lines of the frames asked for (the
/// [`skeleton_rows`]), or why it cannot. The result is what [`import`] gives for the whole file,
/// except that its clip (named `<name> (sampled frames)`) holds only those frames: enough to map
/// the skeleton as the whole file maps, whatever the take's length, and not a clip to play.
///
/// # Errors
/// The header does not parse, or a row asked for is missing or malformed.
pub fn import_bvh_skeleton(header: &[u8], name: &str, rows: &mut RowReader<'_>) -> Result<Imported, ImportError> {
    if header.is_empty() {
        return Err(ImportError::Empty);
    }
    let (f, frames) = bvh::parse_header(header)?;
    let wanted = skeleton_rows(frames);
    let clip = if wanted.is_empty() {
        None
    } else {
        let lines = rows(&wanted).map_err(|e| match e {
            // Worded as the whole-file reader words it.
            RowError::Ended { frames: read, line } => bvh::BvhError {
                line,
                message: format!(
                    "the file ends after {read} of the {frames} frames that Frames: declares (truncated?)"
                ),
            },
            RowError::Read(message) => bvh::BvhError { line: 0, message },
        })?;
        let pairs: Vec<(usize, &str)> = wanted.iter().copied().zip(lines.iter().map(String::as_str)).collect();
        Some(bvh::sparse_clip(&f, &pairs, &format!("{name} (sampled frames)"))?)
    };
    let frame = detect_frame(&f.skeleton, clip.as_ref());
    let mut warnings = f.warnings;
    if frame.unit == "unknown" {
        warnings.push(format!(
            "could not tell the length unit from the height ({:.3} units); assuming an adult of 1.7 m (override with --unit)",
            frame.height
        ));
    }
    let mut im = bvh_like(f.skeleton, clip.into_iter().collect(), frame, f.channels, warnings);
    size_warning(&mut im);
    Ok(im)
}

/// Detects units and axes from a few frames of `clip` spread over its length (the zero-rotation
/// rest pose of some BVH files is not a meaningful pose), or from the rest pose without a clip.
/// End sites count as extra leaf points.
#[must_use]
pub fn detect_frame(skeleton: &Skeleton, clip: Option<&Clip>) -> CoordinateFrame {
    let n = skeleton.len();
    let mut parents: Vec<Option<usize>> = skeleton.parents().to_vec();
    for (j, e) in skeleton.end_sites().iter().enumerate() {
        if e.is_some() {
            parents.push(Some(j));
        }
    }
    let mut local = skeleton.rest_local().to_vec();
    let mut model = vec![glam::Mat4::IDENTITY; n];
    let mut poses: Vec<Vec<Vec3>> = Vec::new();
    let mut times: Vec<Option<f32>> = vec![None];
    match clip {
        Some(c) if c.duration() > 0.0 => times.extend((0..5).map(|k| Some(c.duration() * k as f32 / 4.0))),
        Some(_) => times.push(Some(0.0)),
        None => {}
    }
    for t in times {
        match (t, clip) {
            (Some(t), Some(c)) => c.sample(skeleton, t, &mut local),
            _ => local.copy_from_slice(skeleton.rest_local()),
        }
        crate::pose::local_to_model(skeleton, &local, &mut model);
        let mut p: Vec<Vec3> = model.iter().map(|m| m.w_axis.truncate()).collect();
        for (j, e) in skeleton.end_sites().iter().enumerate() {
            if let Some(e) = e {
                p.push(model[j].transform_point3(*e));
            }
        }
        poses.push(p);
    }
    let refs: Vec<&[Vec3]> = poses.iter().map(Vec::as_slice).collect();
    frame::detect(&refs, &parents)
}

/// A pose in model space: joint and end-site positions.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferencePose {
    /// Joint positions.
    pub positions: Vec<Vec3>,
    /// End-site positions per joint, where the file has them.
    pub tips: Vec<Option<Vec3>>,
    /// Clip time of the pose (`None`: the rest pose).
    pub time: Option<f32>,
}

impl Imported {
    /// The key that face binds ([`crate::face::MorphBind`]) and morph weights
    /// ([`gltf::MorphWeights`]) use for `meshes[mesh]`: its glTF mesh where the file is a glTF
    /// document, else its own index where it has morph targets (an FBX mesh with blend shapes).
    #[must_use]
    pub fn morph_key(&self, mesh: usize) -> Option<usize> {
        let m = self.meshes.get(mesh)?;
        if self.gltf.is_some() {
            m.gltf_mesh
        } else {
            m.primitives.iter().any(|p| !p.morph_positions.is_empty()).then_some(mesh)
        }
    }

    /// The pose that best shows the body: the rest pose, unless a frame of the first clip looks
    /// much more like a standing body (files whose zero-rotation rest is built from rotated
    /// local frames).
    #[must_use]
    pub fn reference_pose(&self) -> ReferencePose {
        let s = &self.skeleton;
        let mut local = s.rest_local().to_vec();
        let mut model = vec![glam::Mat4::IDENTITY; s.len()];
        let mut pose_at = |t: Option<f32>| -> ReferencePose {
            match (t, self.clips.first()) {
                (Some(t), Some(c)) => c.sample(s, t, &mut local),
                _ => local.copy_from_slice(s.rest_local()),
            }
            crate::pose::local_to_model(s, &local, &mut model);
            let positions = model.iter().map(|m| m.w_axis.truncate()).collect();
            let tips = s.end_sites().iter().enumerate().map(|(j, e)| e.map(|e| model[j].transform_point3(e))).collect();
            ReferencePose { positions, tips, time: t }
        };
        // The rest pose, unless it does not stand along the file's up axis or barely stands at
        // all (zero-rotation rests built from rotated local frames); then the frame of the first
        // clip that stands best.
        let score = |pose: &ReferencePose| {
            let (up, q) = frame::pose_quality(&pose.positions, s.parents());
            if up == self.frame.up { q } else { -1.0 + q * 0.1 }
        };
        let rest = pose_at(None);
        let rest_q = score(&rest);
        let Some(clip) = self.clips.first() else { return rest };
        if rest_q >= 0.3 {
            return rest;
        }
        let mut best = (rest_q, rest);
        for k in 0..5 {
            let t = clip.duration() * k as f32 / 4.0;
            let pose = pose_at(Some(t));
            let q = score(&pose);
            if q > best.0 + 0.1 {
                best = (q, pose);
            }
        }
        best.1
    }

    /// Overrides the detected up axis (e.g. `--up z`).
    pub fn set_up(&mut self, up: frame::Axis) {
        self.frame.up = up;
        self.frame.up_source = Provenance::User;
        self.frame.height = self.skeleton.rest_extent(up.vector());
    }

    /// Overrides the detected unit (metres per unit and its name, e.g. `--unit cm`).
    pub fn set_unit(&mut self, name: &str, metres_per_unit: f32) {
        self.frame.unit = name.to_string();
        self.frame.metres_per_unit = metres_per_unit;
        self.frame.unit_source = Provenance::User;
    }
}

/// Why an external URI may not be read, if it may not: a URI scheme (`http:`, `file:`), an
/// absolute path or drive, a `..` step out of the folder, or a NUL byte.
pub(crate) fn refused_uri(uri: &str) -> Option<&'static str> {
    if uri.contains('\0') {
        return Some("it contains a NUL byte");
    }
    if uri.starts_with('/') || uri.starts_with('\\') {
        return Some("it is an absolute path");
    }
    if let Some(colon) = uri.find(':') {
        let scheme = &uri[..colon];
        let is_scheme = !scheme.is_empty()
            && scheme.starts_with(|c: char| c.is_ascii_alphabetic())
            && scheme.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
        if is_scheme {
            return Some(if scheme.len() == 1 { "it names a drive" } else { "it has a URI scheme" });
        }
    }
    if uri.split(['/', '\\']).any(|part| part == "..") {
        return Some("it steps out of the model's folder with ..");
    }
    None
}
