//! glTF import, the animations: one clip per animation, channels mapped onto skeleton joints
//! (through the `joint_from_node` of joints with non-joint ancestors), the frame rate estimated
//! from the key spacing.

use std::collections::HashMap;

use glam::{Mat4, Quat, Vec3};
use gltf::animation::util::ReadOutputs;

use crate::{
    io::ImportError,
    math::Transform,
    motion::{Clip, Interpolation, JointTrack, Track, TrackError},
    skeleton::Skeleton,
};

/// Every animation that animates a joint, as a clip. An animation named by nothing is called
/// `clip_name` when it is the only one, else `animation{i}`. Animations that animate no joint or
/// cannot be read are left out with a warning; non-finite values fail the import.
pub(super) fn read_animations(
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
    node_to_joint: &HashMap<usize, usize>,
    joint_pre: &[Mat4],
    skeleton: &Skeleton,
    clip_name: &str,
    warnings: &mut Vec<String>,
) -> Result<Vec<Clip>, ImportError> {
    let mut clips = Vec::new();
    for anim in doc.animations() {
        let aname = anim.name().map_or_else(
            || if doc.animations().count() == 1 { clip_name.to_string() } else { format!("animation{}", anim.index()) },
            str::to_string,
        );
        let place = format!("animations[{}]", anim.index());
        match read_animation(&anim, buffers, node_to_joint, joint_pre, skeleton, &aname, warnings) {
            Ok(Some(c)) => clips.push(c),
            Ok(None) => warnings.push(format!("{place} ({aname:?}) animates no joint and is left out")),
            Err(AnimError::LeftOut(m)) => warnings.push(format!("{place} ({aname:?}): {m}; the animation is left out")),
            Err(AnimError::Fatal(m)) => return Err(ImportError::gltf(&place, m)),
        }
    }
    Ok(clips)
}

/// Why an animation was not read: a problem that leaves it out (with a warning), or data no
/// file may hold (NaN or infinite values), which fails the import.
enum AnimError {
    LeftOut(String),
    Fatal(String),
}

/// A track error: non-finite values are fatal (with the channel), the rest leave the channel out.
fn track_problem(e: &TrackError, name: &str, place: &str, warnings: &mut Vec<String>) -> Option<AnimError> {
    if matches!(e, TrackError::NonFinite(_)) {
        return Some(AnimError::Fatal(format!("{place}: {e} (not finite)")));
    }
    warnings.push(format!("animation {name:?} {place}: {e}; channel ignored"));
    None
}

/// Why a channel's sampler cannot be read as its target path needs (the glTF crate's reader
/// assumes the types the specification allows, and panics on others): times must be scalar
/// floats; translations and scales three-component; rotations four-component and weights
/// scalar, either of them float or normalised 8- or 16-bit integers.
fn unreadable(ch: &gltf::animation::Channel<'_>) -> Option<String> {
    use gltf::{
        accessor::{DataType, Dimensions},
        animation::Property,
    };
    let (input, output) = (ch.sampler().input(), ch.sampler().output());
    if (input.data_type(), input.dimensions()) != (DataType::F32, Dimensions::Scalar) {
        return Some(format!(
            "its times (accessor {}) are {:?} {:?}, not scalar floats",
            input.index(),
            input.dimensions(),
            input.data_type()
        ));
    }
    let quantised = matches!(output.data_type(), DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16);
    let ok = match ch.target().property() {
        Property::Translation | Property::Scale => output.dimensions() == Dimensions::Vec3,
        Property::Rotation => {
            output.dimensions() == Dimensions::Vec4 && (output.data_type() == DataType::F32 || quantised)
        }
        Property::MorphTargetWeights => {
            output.dimensions() == Dimensions::Scalar && (output.data_type() == DataType::F32 || quantised)
        }
    };
    (!ok).then(|| {
        format!(
            "its {:?} values (accessor {}) are {:?} {:?}, which glTF does not allow there",
            ch.target().property(),
            output.index(),
            output.dimensions(),
            output.data_type()
        )
    })
}

/// One animation as a clip (`None` when no channel animates a joint).
fn read_animation(
    anim: &gltf::Animation,
    buffers: &[Vec<u8>],
    node_to_joint: &HashMap<usize, usize>,
    joint_pre: &[Mat4],
    skeleton: &Skeleton,
    name: &str,
    warnings: &mut Vec<String>,
) -> Result<Option<Clip>, AnimError> {
    let mut per_joint: HashMap<usize, JointTrack> = HashMap::new();
    let mut spacing = f32::INFINITY;
    for ch in anim.channels() {
        let node = ch.target().node().index();
        let Some(&j) = node_to_joint.get(&node) else { continue };
        if let Some(why) = unreadable(&ch) {
            warnings.push(format!("animation {name:?} channels[{}]: {why}; channel ignored", ch.index()));
            continue;
        }
        let reader = ch.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
        let Some(times) = reader.read_inputs() else { continue };
        let times: Vec<f32> = times.collect();
        for w in times.windows(2) {
            let d = w[1] - w[0];
            if d > 1e-6 {
                spacing = spacing.min(d);
            }
        }
        let interp = match ch.sampler().interpolation() {
            gltf::animation::Interpolation::Step => Interpolation::Step,
            gltf::animation::Interpolation::Linear => Interpolation::Linear,
            gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
        };
        let entry =
            per_joint.entry(j).or_insert(JointTrack { joint: j, translation: None, rotation: None, scale: None });
        let place = format!("channels[{}]", ch.index());
        match channel_track(reader.read_outputs(), times, interp, &joint_pre[j]) {
            Ok(Some(ChannelTrack::Translation(t))) => entry.translation = Some(t),
            Ok(Some(ChannelTrack::Rotation(t))) => entry.rotation = Some(t),
            Ok(Some(ChannelTrack::Scale(t))) => entry.scale = Some(t),
            Ok(None) => {}
            Err(e) => {
                if let Some(fatal) = track_problem(&e, name, &place, warnings) {
                    return Err(fatal);
                }
            }
        }
    }
    let tracks: Vec<JointTrack> = per_joint
        .into_values()
        .filter(|t| t.translation.is_some() || t.rotation.is_some() || t.scale.is_some())
        .collect();
    if tracks.is_empty() {
        return Ok(None);
    }
    let rate = snap_rate(if spacing.is_finite() { 1.0 / spacing } else { 30.0 });
    Clip::new(name, rate, tracks, skeleton.len()).map(Some).map_err(|e| AnimError::LeftOut(e.to_string()))
}

/// The track one channel gives.
enum ChannelTrack {
    Translation(Track<Vec3>),
    Rotation(Track<Quat>),
    Scale(Track<Vec3>),
}

/// A channel's output values as a track in the joint's frame (`pre`: its `joint_from_node`);
/// `None` for morph target weights or no outputs. Rotations are normalised (not cubic tangents).
fn channel_track(
    outputs: Option<ReadOutputs>,
    times: Vec<f32>,
    interp: Interpolation,
    pre_matrix: &Mat4,
) -> Result<Option<ChannelTrack>, TrackError> {
    let pre = Transform::from_mat4(pre_matrix);
    let pre_is_identity = pre_matrix.abs_diff_eq(Mat4::IDENTITY, 1e-7);
    Ok(Some(match outputs {
        Some(ReadOutputs::Translations(it)) => {
            let v: Vec<Vec3> = it
                .map(|t| {
                    let t = Vec3::from(t);
                    if pre_is_identity { t } else { pre_matrix.transform_point3(t) }
                })
                .collect();
            ChannelTrack::Translation(Track::new(times, v, interp)?)
        }
        Some(ReadOutputs::Rotations(it)) => {
            let tangents = interp == Interpolation::CubicSpline;
            let v: Vec<Quat> = it
                .into_f32()
                .enumerate()
                .map(|(i, q)| {
                    let q = Quat::from_array(q);
                    let is_tangent = tangents && i % 3 != 1;
                    let q = if is_tangent { q } else { q.normalize() };
                    if pre_is_identity { q } else { pre.rotation * q }
                })
                .collect();
            ChannelTrack::Rotation(Track::new(times, v, interp)?)
        }
        Some(ReadOutputs::Scales(it)) => {
            let v: Vec<Vec3> =
                it.map(|s| if pre_is_identity { Vec3::from(s) } else { pre.scale * Vec3::from(s) }).collect();
            ChannelTrack::Scale(Track::new(times, v, interp)?)
        }
        Some(ReadOutputs::MorphTargetWeights(_)) | None => return Ok(None),
    }))
}

/// Rounds an estimated frame rate to a common one when within 2 %.
fn snap_rate(r: f32) -> f32 {
    const COMMON: [f32; 11] = [12.0, 15.0, 24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 90.0, 120.0, 240.0];
    COMMON
        .iter()
        .copied()
        .find(|c| (r - c).abs() / c < 0.02)
        .unwrap_or((r * 100.0).round() / 100.0)
        .clamp(1.0, 10_000.0)
}
