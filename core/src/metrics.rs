//! Quality of a retargeted clip, in units relative to each character's size so scales cancel.
//!
//! - foot slide: mean horizontal speed of each foot's planted point (heel or toes, whichever
//!   the source has down; the slower of the two where both are) on the frames where the source
//!   foot is in contact, in leg lengths per second;
//! - contact F1 between source contacts and contacts detected the same way on the target;
//! - share of frames with a heel or toe below the floor (by more than 1 % of the leg length);
//! - jerk ratio: mean |d³p/dt³| of the mapped joints, target over source (each in leg lengths);
//! - mean angle between source and target world directions of the arm bones, and of the leg bones;
//! - heading against travel: how the pelvis faces against where the hips go, target and source;
//! - the 99.9th percentile of the jerk, target over source;
//! - largest relative bone-length change of the target over the clip.

use glam::{Quat, Vec3};
use serde::Serialize;

use crate::{
    mapping::{HUMANOID, JointMap, bone},
    math::Transform,
    motion::Clip,
    retarget::{Retargeter, footplant::foot_contacts, world_fk},
    skeleton::Skeleton,
};

/// The metrics of one transfer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Metrics {
    /// Target foot slide during source contacts, leg lengths per second.
    pub foot_slide: f32,
    /// The source's own foot slide during its contacts, leg lengths per second.
    pub source_foot_slide: f32,
    /// F1 score of target contacts against source contacts.
    pub contact_f1: f32,
    /// Share of frames with a foot below the floor.
    pub below_floor: f32,
    /// Mean jerk of the target over that of the source.
    pub jerk_ratio: f32,
    /// Mean angle between source and target arm-bone directions, degrees.
    pub arm_direction_error_deg: f32,
    /// Mean angle between source and target leg-bone directions, degrees.
    pub leg_direction_error_deg: f32,
    /// Mean cosine between the way the target's pelvis faces (its thighs' line turned from the
    /// rest's) and the way its hips travel, where they travel: +1 forward, -1 backward.
    pub heading_travel: f32,
    /// The same for the source.
    pub source_heading_travel: f32,
    /// 99.9th percentile of the target's joint jerk over the source's (each in leg lengths).
    pub jerk_p999_ratio: f32,
    /// Per foot (left, right): the target foot's mean jerk over the source foot's, so a pop is
    /// found where it happens.
    pub foot_jerk_ratio: [f32; 2],
    /// Per foot (left, right): the 99.9th percentile of the target foot's jerk over the source's.
    pub foot_jerk_p999_ratio: [f32; 2],
    /// Largest relative change of a target bone length.
    pub bone_length_change: f32,
    /// Frames evaluated.
    pub frames: usize,
}

struct Track3 {
    points: Vec<Vec<Vec3>>,
}

fn world_positions(
    s: &Skeleton,
    poses: impl Iterator<Item = Vec<Transform>>,
    rot: Quat,
    scale: f32,
) -> (Track3, Vec<Vec<Quat>>) {
    let n = s.len();
    let (mut r, mut p, mut sc) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
    let mut points = Vec::new();
    let mut rots = Vec::new();
    for pose in poses {
        world_fk(s, &pose, rot, scale, &mut r, &mut p, &mut sc);
        points.push(p.clone());
        rots.push(r.clone());
    }
    (Track3 { points }, rots)
}
/// Evaluates `target_poses` (one per frame of `clip`) against the source clip.
///
/// Both clips are taken to world space once; then the foot metrics (`Transfer::feet`), the
/// jerk ratio, the arm-direction error and the bone-length change are computed from them.
#[must_use]
pub fn evaluate(
    rt: &Retargeter,
    source: &Skeleton,
    clip: &Clip,
    src_map: &JointMap,
    target: &Skeleton,
    target_poses: &[Vec<Transform>],
    tgt_map: &JointMap,
) -> Metrics {
    let frames = target_poses.len();
    if frames == 0 {
        return Metrics::default();
    }
    let (_, s_rot, s_scale) = rt.source_world();
    let (floor, t_rot, t_scale) = rt.target_world();
    let src_poses = (0..frames).map(|f| {
        let mut l = source.rest_local().to_vec();
        clip.sample(source, clip.frame_time(f), &mut l);
        l
    });
    let (sp, _) = world_positions(source, src_poses, s_rot, s_scale);
    let (tp, _) = world_positions(target, target_poses.iter().cloned(), t_rot, t_scale);
    let dt = clip.frame_period();
    let (src_len, tgt_len) = rt.leg_lengths();
    let (src_len, tgt_len) = (src_len.max(1e-6), tgt_len.max(1e-6));
    let transfer = Transfer { src: sp, tgt: tp, src_map, tgt_map, dt, src_len, tgt_len, frames };
    let feet = transfer.feet(floor);
    let ((jerk_ratio, jerk_p999_ratio), feet_jerk) = transfer.jerk_ratio();
    let arm_direction_error_deg = transfer.direction_error_deg(&[("UpperArm", "LowerArm"), ("LowerArm", "Hand")]);
    let leg_direction_error_deg = transfer.direction_error_deg(&[("UpperLeg", "LowerLeg"), ("LowerLeg", "Foot")]);
    let source_heading_travel = heading_travel(&transfer.src.points, rt.source_rest_positions(), src_map, src_len, dt);
    let heading_travel = heading_travel(&transfer.tgt.points, rt.target_rest_positions(), tgt_map, tgt_len, dt);
    let change = bone_length_change(rt, target, target_poses, &transfer.tgt, tgt_len);
    Metrics {
        foot_slide: feet.foot_slide,
        source_foot_slide: feet.source_foot_slide,
        contact_f1: feet.contact_f1,
        below_floor: feet.below_floor,
        jerk_ratio,
        arm_direction_error_deg,
        leg_direction_error_deg,
        heading_travel,
        source_heading_travel,
        jerk_p999_ratio,
        foot_jerk_ratio: [feet_jerk[0].0, feet_jerk[1].0],
        foot_jerk_p999_ratio: [feet_jerk[0].1, feet_jerk[1].1],
        bone_length_change: change,
        frames,
    }
}

/// [`evaluate`] on a written file, the way a reader of it sees it: `bytes` (BVH or GLB, as
/// `format` says) re-imported, the target map carried over by joint name, the file's rest pose
/// and axes taken as the target's, its clip named as the source's (else its last) sampled frame
/// by frame against the source's `clip`. A writer that turned, scaled or garbled the motion
/// shows here; the in-memory poses would not show it. `axes`: the frame the bytes were written
/// in, where the format cannot say it (BVH has no axes, units or rest rotations: readers take
/// them as the file's author meant them, here the target's frame, and the target's rest
/// rotations by joint name, so the rest stands as the character's); `None` to take what the
/// importer finds.
///
/// # Errors
/// When the bytes do not import, hold no clip, lack a mapped joint, or the retargeter cannot be
/// built for them.
pub fn evaluate_file(
    bytes: &[u8],
    format: crate::io::Format,
    source: (&Skeleton, &crate::CoordinateFrame, &JointMap),
    clip: &Clip,
    target: (&Skeleton, &JointMap),
    axes: Option<&crate::CoordinateFrame>,
    options: crate::retarget::RetargetOptions,
) -> Result<Metrics, String> {
    let mut written = crate::io::import(bytes, Some(format), "written", &|_| None).map_err(|e| e.to_string())?;
    if let Some(axes) = axes {
        written.frame = axes.clone();
        let mut raw = written.skeleton.to_raw();
        for j in &mut raw.joints {
            if let Some(t) = target.0.find(&j.name) {
                j.rest.rotation = target.0.rest_local()[t].rotation;
            }
        }
        if let Ok((s, order)) = Skeleton::from_raw(&raw)
            && order.iter().enumerate().all(|(i, &o)| i == o)
        {
            written.skeleton = s;
        }
    }
    let map = crate::mapping::MapFile::new(target.0, target.1).apply(&written.skeleton).map_err(|e| e.to_string())?;
    let named = written.clips.iter().find(|c| c.name() == clip.name());
    let Some(out) = named.or(written.clips.last()) else { return Err("the written file holds no clip".to_string()) };
    let rt = Retargeter::new(source, (&written.skeleton, &written.frame, &map), options).map_err(|e| e.to_string())?;
    let frames = out.frame_count().min(clip.frame_count());
    let s = &written.skeleton;
    let poses: Vec<Vec<Transform>> = (0..frames)
        .map(|f| {
            let mut local = s.rest_local().to_vec();
            out.sample(s, out.frame_time(f), &mut local);
            local
        })
        .collect();
    Ok(evaluate(&rt, source.0, clip, source.2, s, &poses, &map))
}

/// A transfer in world space: source and target joint positions per frame (metres), the maps,
/// the frame time and the leg lengths every metric divides by.
struct Transfer<'a> {
    src: Track3,
    tgt: Track3,
    src_map: &'a JointMap,
    tgt_map: &'a JointMap,
    dt: f32,
    src_len: f32,
    tgt_len: f32,
    frames: usize,
}

/// The foot metrics of a transfer.
struct FootMetrics {
    foot_slide: f32,
    source_foot_slide: f32,
    contact_f1: f32,
    below_floor: f32,
}

impl Transfer<'_> {
    /// Foot slide (target and source), contact F1 and the share of frames below the `floor`.
    fn feet(&self, floor: f32) -> FootMetrics {
        let (sp, tp, src_map, tgt_map) = (&self.src, &self.tgt, self.src_map, self.tgt_map);
        let (dt, src_len, tgt_len, frames) = (self.dt, self.src_len, self.tgt_len, self.frames);
        // Foot slide and contacts.
        let (mut slide_t, mut slide_s, mut n_contact) = (0.0f32, 0.0f32, 0usize);
        let (mut tp_count, mut fp_count, mut fn_count) = (0usize, 0usize, 0usize);
        let mut below = vec![false; frames];
        for side in ["left", "right"] {
            let js = |b: &str| bone(&format!("{side}{b}")).and_then(|b| src_map.get(b));
            let jt = |b: &str| bone(&format!("{side}{b}")).and_then(|b| tgt_map.get(b));
            let (Some(sa), Some(ta)) = (js("Foot"), jt("Foot")) else { continue };
            let st = js("Toes").unwrap_or(sa);
            let tt = jt("Toes").unwrap_or(ta);
            // Per foot and frame: the speed of its planted point. Where heel and ball are both
            // down, the foot slides only if neither holds still (rolling over the ball while the
            // heel peels off is not sliding), so the slower of the two counts.
            let h = |pts: &[Vec3], f: usize| {
                let (a, b) = (pts[f], pts[f - 1]);
                Vec3::new(a.x - b.x, 0.0, a.z - b.z).length() / dt
            };
            let mut foot: Vec<Option<(f32, f32)>> = vec![None; frames];
            let pts = |w: &Track3, j: usize| -> Vec<Vec3> { w.points.iter().map(|p| p[j]).collect() };
            let (s_heel, s_toe, t_heel, t_toe) = (pts(sp, sa), pts(sp, st), pts(tp, ta), pts(tp, tt));
            let s_flags = foot_contacts(&s_heel, &s_toe, src_len, dt);
            let t_flags = foot_contacts(&t_heel, &t_toe, tgt_len, dt);
            for ((s_pts, t_pts), (sc, tc)) in
                [(&s_heel, &t_heel), (&s_toe, &t_toe)].into_iter().zip(s_flags.iter().zip(t_flags.iter()))
            {
                for f in 1..frames {
                    if sc[f] && sc[f - 1] {
                        let v = (h(t_pts, f) / tgt_len, h(s_pts, f) / src_len);
                        foot[f] = Some(foot[f].map_or(v, |(t, s)| (t.min(v.0), s.min(v.1))));
                    }
                }
                for f in 0..frames {
                    match (sc[f], tc[f]) {
                        (true, true) => tp_count += 1,
                        (false, true) => fp_count += 1,
                        (true, false) => fn_count += 1,
                        _ => {}
                    }
                    if t_pts[f].y < floor - 0.01 * tgt_len {
                        below[f] = true;
                    }
                }
            }
            for (t, s) in foot.into_iter().flatten() {
                slide_t += t;
                slide_s += s;
                n_contact += 1;
            }
        }
        let foot_slide = if n_contact > 0 { slide_t / n_contact as f32 } else { 0.0 };
        let source_foot_slide = if n_contact > 0 { slide_s / n_contact as f32 } else { 0.0 };
        let contact_f1 =
            if tp_count == 0 { 0.0 } else { 2.0 * tp_count as f32 / (2 * tp_count + fp_count + fn_count) as f32 };
        let below_floor = below.iter().filter(|&&b| b).count() as f32 / frames as f32;
        FootMetrics { foot_slide, source_foot_slide, contact_f1, below_floor }
    }

    /// Mean jerk of the mapped joints, target over source (each in leg lengths); 1 when the
    /// source does not move.
    /// Mean and 99.9th-percentile jerk ratios (target over source) over all mapped joints, and
    /// the same per foot (left, right; 1 where a foot is unmapped).
    fn jerk_ratio(&self) -> ((f32, f32), [(f32, f32); 2]) {
        let (sp, tp, src_map, tgt_map) = (&self.src, &self.tgt, self.src_map, self.tgt_map);
        let (dt, src_len, tgt_len, frames) = (self.dt, self.src_len, self.tgt_len, self.frames);
        // Jerk of the mapped joints.
        let pairs: Vec<(usize, usize)> =
            (0..HUMANOID.len()).filter_map(|b| Some((src_map.get(b)?, tgt_map.get(b)?))).collect();
        // Mean and 99.9th percentile of |d³p/dt³| over the joints and frames.
        let jerk = |pts: &Vec<Vec<Vec3>>, joints: &[usize], size: f32| -> (f32, f32) {
            if frames < 4 {
                return (0.0, 0.0);
            }
            let mut all = Vec::with_capacity((frames - 3) * joints.len());
            for f in 3..frames {
                for &j in joints {
                    let d3 = pts[f][j] - pts[f - 1][j] * 3.0 + pts[f - 2][j] * 3.0 - pts[f - 3][j];
                    all.push(d3.length() / (dt * dt * dt) / size);
                }
            }
            if all.is_empty() {
                return (0.0, 0.0);
            }
            let mean = all.iter().sum::<f32>() / all.len() as f32;
            all.sort_by(f32::total_cmp);
            (mean, all[((all.len() - 1) as f32 * 0.999).round() as usize])
        };
        let sj: Vec<usize> = pairs.iter().map(|p| p.0).collect();
        let tj: Vec<usize> = pairs.iter().map(|p| p.1).collect();
        let (js_, jt_) = (jerk(&sp.points, &sj, src_len), jerk(&tp.points, &tj, tgt_len));
        let ratio = |t: f32, s: f32| if s > 1e-9 { t / s } else { 1.0 };
        let foot = |name: &str| -> (f32, f32) {
            let Some((s, t)) = bone(name).and_then(|b| Some((src_map.get(b)?, tgt_map.get(b)?))) else {
                return (1.0, 1.0);
            };
            let (a, b) = (jerk(&sp.points, &[s], src_len), jerk(&tp.points, &[t], tgt_len));
            (ratio(b.0, a.0), ratio(b.1, a.1))
        };
        ((ratio(jt_.0, js_.0), ratio(jt_.1, js_.1)), [foot("leftFoot"), foot("rightFoot")])
    }

    /// Mean angle between source and target world directions of the `bones` (pairs of canonical
    /// bone names without their side: from, to), both sides, degrees.
    fn direction_error_deg(&self, bones: &[(&str, &str)]) -> f32 {
        let (sp, tp, src_map, tgt_map) = (&self.src, &self.tgt, self.src_map, self.tgt_map);
        let frames = self.frames;
        let mut angle_sum = 0.0;
        let mut angle_n = 0usize;
        for side in ["left", "right"] {
            for &(a, b) in bones {
                let g = |m: &JointMap, x: &str| bone(&format!("{side}{x}")).and_then(|bb| m.get(bb));
                let (Some(sa), Some(sb), Some(ta), Some(tb)) =
                    (g(src_map, a), g(src_map, b), g(tgt_map, a), g(tgt_map, b))
                else {
                    continue;
                };
                for f in 0..frames {
                    let ds = (sp.points[f][sb] - sp.points[f][sa]).normalize_or_zero();
                    let dtg = (tp.points[f][tb] - tp.points[f][ta]).normalize_or_zero();
                    angle_sum += ds.dot(dtg).clamp(-1.0, 1.0).acos().to_degrees();
                    angle_n += 1;
                }
            }
        }
        if angle_n > 0 { angle_sum / angle_n as f32 } else { 0.0 }
    }
}

/// Mean cosine between the way a body faces and the way its hips travel over half a second, on
/// the frames where they travel at least a tenth of a leg length per second (`points` per frame,
/// `rest` the rest pose facing +Z, in one world; `size` the leg length, `dt` the frame time). The
/// body faces the rest's way turned about up as the line from its right thigh to its left has
/// turned from the rest. 0 where nothing travels or the thighs are not mapped.
#[must_use]
pub fn heading_travel(points: &[Vec<Vec3>], rest: &[Vec3], map: &JointMap, size: f32, dt: f32) -> f32 {
    let j = |b: &str| bone(b).and_then(|b| map.get(b));
    let (Some(hips), Some(left), Some(right)) = (j("hips"), j("leftUpperLeg"), j("rightUpperLeg")) else {
        return 0.0;
    };
    let flat = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
    let rest_line = flat(rest[left] - rest[right]).normalize_or_zero();
    let half = ((0.25 / dt.max(1e-6)).round() as usize).max(1);
    let (mut sum, mut n) = (0.0f32, 0usize);
    for f in half..points.len().saturating_sub(half) {
        let travel = flat(points[f + half][hips] - points[f - half][hips]);
        let line = flat(points[f][left] - points[f][right]).normalize_or_zero();
        if travel.length() < 0.1 * size * (2 * half) as f32 * dt || line == Vec3::ZERO || rest_line == Vec3::ZERO {
            continue;
        }
        let facing = flat(Quat::from_rotation_arc(rest_line, line) * Vec3::Z).normalize_or_zero();
        sum += facing.dot(travel.normalize());
        n += 1;
    }
    if n > 0 { sum / n as f32 } else { 0.0 }
}

/// Largest relative change of a target bone length over the clip (`tp` the target's world
/// positions, `tgt_len` its leg length): bones whose joint translation is animated, and helper
/// stubs shorter than 1 % of the leg length, are left out.
fn bone_length_change(
    rt: &Retargeter,
    target: &Skeleton,
    target_poses: &[Vec<Transform>],
    tp: &Track3,
    tgt_len: f32,
) -> f32 {
    // Bone lengths.
    let rest = rt.target_rest_positions();
    let mut change = 0.0f32;
    for j in 0..target.len() {
        let Some(p) = target.parent(j) else { continue };
        // Joints whose translation is animated (the hips) move by design.
        if target_poses.iter().any(|pose| pose[j].translation != target.rest_local()[j].translation) {
            continue;
        }
        let l0 = rest[j].distance(rest[p]);
        // Helper stubs a fraction of a millimetre long only measure float noise.
        if l0 < 0.01 * tgt_len {
            continue;
        }
        for pts in &tp.points {
            change = change.max((pts[j].distance(pts[p]) - l0).abs() / l0);
        }
    }
    change
}

/// How a transfer measures against a bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Grade {
    /// Within the bar.
    Pass,
    /// Over the bar, within twice its margin: worth a look.
    Warn,
    /// Well over the bar.
    Fail,
}

/// One measure of a transfer against the project's bar for it.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Check {
    /// What is measured.
    pub name: &'static str,
    /// The value, in `unit`.
    pub value: f32,
    /// Its unit (`×` for a ratio).
    pub unit: &'static str,
    /// The bar, as text.
    pub bar: String,
    /// Against the bar.
    pub grade: Grade,
}

/// A transfer (`with` foot plants, and `without`) against the project's bars, the ones the
/// corpus tests hold every transfer to: foot slide at most 1.2× the source's (plus a thousandth
/// of a leg per second of IK tolerance), jerk with foot plants at most 1.15× the jerk without,
/// contact F1 at least 0.8, a foot below the floor in at most 1 % of the frames, arm directions
/// within 3° of the source's. Over a bar is a warning; over twice its margin a failure.
#[must_use]
pub fn checks(with: &Metrics, without: &Metrics) -> Vec<Check> {
    // Upper bars: pass at or under `bar`, warn to `warn`, else fail.
    let over = |value: f32, bar: f32, warn: f32| {
        if !value.is_finite() || value > warn {
            Grade::Fail
        } else if value > bar {
            Grade::Warn
        } else {
            Grade::Pass
        }
    };
    let slide_bar = 1.2 * with.source_foot_slide + 1e-3;
    let (slide, jerk) = (slide_ratio(with), jerk_over_without(with, without));
    let f1 = with.contact_f1;
    // No source contact at all (a jump, a clip in the air): there is no F1 to take.
    let no_contacts = f1 == 0.0 && with.foot_slide == 0.0 && with.source_foot_slide == 0.0;
    let mut all = vec![
        Check {
            name: "foot slide",
            value: slide,
            unit: "× source",
            bar: "≤ 1.2× the source's".into(),
            grade: over(with.foot_slide, slide_bar, 2.0 * slide_bar),
        },
        Check {
            name: "jerk",
            value: jerk,
            unit: "× without plants",
            bar: "≤ 1.15× without foot plants".into(),
            grade: over(jerk, 1.15, 1.3),
        },
        Check {
            name: "contact F1",
            value: f1,
            unit: "",
            bar: "≥ 0.8".into(),
            grade: if f1 >= 0.8 {
                Grade::Pass
            } else if f1 >= 0.6 {
                Grade::Warn
            } else {
                Grade::Fail
            },
        },
        Check {
            name: "below floor",
            value: 100.0 * with.below_floor,
            unit: "% of frames",
            bar: "≤ 1 %".into(),
            grade: over(with.below_floor, 0.01, 0.02),
        },
        Check {
            name: "arm direction",
            value: with.arm_direction_error_deg,
            unit: "°",
            bar: "≤ 3°".into(),
            grade: over(with.arm_direction_error_deg, 3.0, 6.0),
        },
    ];
    if no_contacts {
        all.retain(|c| c.name != "contact F1");
    }
    all
}

/// Foot slide over the source's, the source's floored at a thousandth of a leg per second (the
/// bars' IK tolerance), so a standing clip's near-zero slide does not read as a large ratio.
#[must_use]
pub fn slide_ratio(m: &Metrics) -> f32 {
    m.foot_slide / m.source_foot_slide.max(1e-3)
}

/// Jerk with foot plants over jerk without.
#[must_use]
pub fn jerk_over_without(with: &Metrics, without: &Metrics) -> f32 {
    with.jerk_ratio / without.jerk_ratio.max(1e-6)
}

/// The worst grade of `checks` (a pass when there are none).
#[must_use]
pub fn worst(checks: &[Check]) -> Grade {
    checks.iter().map(|c| c.grade).max().unwrap_or(Grade::Pass)
}
