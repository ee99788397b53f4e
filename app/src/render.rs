//! `retarget render`: headless images of a file, or of a retarget side by side with foot paths.

use std::path::Path;

use glam::{Quat, Vec3};
use retarget_core::{
    Imported, Transform,
    mapping::{self, JointMap},
    retarget::{self, RetargetOptions, Retargeter, world_fk, world_from_model},
};
use retarget_renderer::{OrbitCamera, RenderContext, Scene, SkeletonStyle, View};

/// Camera presets.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ViewPreset {
    /// Facing the character.
    Front,
    /// From the character's left.
    Side,
    /// From above.
    Top,
    /// From the front left, a little above.
    #[default]
    ThreeQuarter,
    /// A close-up of the face from the front (the head and what hangs from it), without the
    /// skeleton over it.
    Face,
}

impl ViewPreset {
    fn camera(self) -> OrbitCamera {
        let (yaw, pitch) = match self {
            Self::Front => (0.0, 0.05),
            Self::Side => (std::f32::consts::FRAC_PI_2, 0.05),
            Self::Top => (0.0, 1.5),
            Self::ThreeQuarter => (0.6, 0.3),
            Self::Face => (0.0, 0.0),
        };
        OrbitCamera { yaw, pitch, ..Default::default() }
    }
}

/// Background and palette.
const BACKGROUND: [f32; 4] = [0.149, 0.157, 0.18, 1.0];
const GRID: [f32; 4] = [0.3, 0.31, 0.34, 1.0];
const SOURCE_PATH: [f32; 4] = [0.55, 0.55, 0.6, 1.0];
const RAW_PATH: [f32; 4] = [0.95, 0.45, 0.35, 1.0];
const FINAL_PATH: [f32; 4] = [0.35, 0.85, 0.5, 1.0];
const CONTACT: [f32; 4] = [1.0, 0.85, 0.3, 1.0];
const MARKER: [f32; 4] = [1.0, 0.3, 0.55, 1.0];

/// The inverse bind matrix of every skeleton joint for one mesh (identity for joints outside its
/// skin), and for a rigid mesh the one joint it follows (its placement is that joint's bind
/// matrix). `None` for a mesh that follows no joint of the skeleton.
pub(crate) fn bind_matrices(im: &Imported, mesh: &retarget_core::io::Mesh) -> Option<(Vec<glam::Mat4>, Option<usize>)> {
    use retarget_core::io::MeshKind;
    let n = im.skeleton.len();
    let mut ibm = vec![glam::Mat4::IDENTITY; n];
    let rigid = match mesh.kind {
        MeshKind::Skinned { skin } => {
            let skin = im.skins.get(skin)?;
            for (slot, &j) in skin.joints.iter().enumerate() {
                if let (Some(m), Some(dst)) = (skin.inverse_bind.get(slot), ibm.get_mut(j)) {
                    *dst = *m;
                }
            }
            None
        }
        MeshKind::Rigid { joint, joint_from_mesh } if joint < n => {
            ibm[joint] = joint_from_mesh;
            Some(joint)
        }
        _ => return None,
    };
    Some((ibm, rigid))
}

/// The skinned and rigid meshes of a character as renderer data (one per primitive, with its
/// morph targets), each with the inverse bind matrix of every skeleton joint (identity for joints
/// outside its skin) and the mesh's morph key (what face binds name: [`Imported::morph_key`]).
#[must_use]
pub fn skinned_meshes(im: &Imported) -> Vec<(retarget_renderer::MeshData, Vec<glam::Mat4>, Option<usize>)> {
    let n = im.skeleton.len();
    let mut out = Vec::new();
    // Decode each texture once (a character often shares one atlas between meshes).
    let textures: Vec<Option<(u32, u32, Vec<u8>)>> = im
        .textures
        .iter()
        .map(|t| {
            let img = image::load_from_memory(&t.bytes).ok()?.to_rgba8();
            let (w, h) = img.dimensions();
            (w <= 8192 && h <= 8192).then(|| (w, h, img.into_raw()))
        })
        .collect();
    for (mesh_index, mesh) in im.meshes.iter().enumerate() {
        let Some((ibm, rigid)) = bind_matrices(im, mesh) else { continue };
        for prim in &mesh.primitives {
            let count = prim.positions.len();
            let influences: Vec<([u32; 4], [f32; 4])> = match (rigid, &prim.joints, &prim.weights) {
                (Some(j), _, _) => vec![([j as u32, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]); count],
                (None, Some(js), Some(ws)) if js.len() == count && ws.len() == count => js
                    .iter()
                    .zip(ws)
                    .map(|(j, w)| (j.map(|j| u32::from(j).min(n.saturating_sub(1) as u32)), *w))
                    .collect(),
                _ => continue,
            };
            let vertices = (0..count)
                .map(|v| retarget_renderer::MeshVertexGpu {
                    position: prim.positions[v],
                    normal: prim.normals.as_ref().and_then(|n| n.get(v).copied()).unwrap_or([0.0, 1.0, 0.0]),
                    joints: influences[v].0,
                    weights: influences[v].1,
                    uv: prim.uvs.as_ref().and_then(|u| u.get(v).copied()).unwrap_or([0.0, 0.0]),
                })
                .collect();
            // The base-colour texture, decoded (PNG or JPEG); one that does not decode is left out.
            let texture =
                prim.uvs.as_ref().and(prim.base_color_texture).and_then(|t| textures.get(t).cloned().flatten());
            // Base colour factors are linear; the target stores display values.
            let c = prim.base_color;
            let srgb = |x: f32| if x <= 0.003_130_8 { x * 12.92 } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
            let color = [srgb(c[0]), srgb(c[1]), srgb(c[2]), 1.0];
            let morphs = prim.morph_positions.clone();
            out.push((
                retarget_renderer::MeshData { vertices, indices: prim.indices.clone(), color, texture, morphs },
                ibm.clone(),
                im.morph_key(mesh_index),
            ));
        }
    }
    out
}

/// Skinning matrices (world from bind pose) of every joint for a pose.
#[must_use]
pub fn skin_matrices(im: &Imported, pose: &[Transform], inverse_bind: &[glam::Mat4]) -> Vec<[f32; 16]> {
    let n = im.skeleton.len();
    let mut model = vec![glam::Mat4::IDENTITY; n];
    retarget_core::pose::local_to_model(&im.skeleton, pose, &mut model);
    let world = glam::Mat4::from_scale_rotation_translation(
        Vec3::splat(im.frame.metres_per_unit),
        world_from_model(&im.frame),
        Vec3::ZERO,
    );
    model.iter().zip(inverse_bind).map(|(m, ibm)| (world * *m * *ibm).to_cols_array()).collect()
}

/// A mesh on the GPU with the inverse bind matrix of every skeleton joint and the morph key it
/// shows.
pub type UploadedMesh = (std::sync::Arc<retarget_renderer::GpuMesh>, Vec<glam::Mat4>, Option<usize>);

/// Uploads a character's meshes.
#[must_use]
pub fn upload(ctx: &RenderContext, im: &Imported) -> Vec<UploadedMesh> {
    skinned_meshes(im).into_iter().map(|(data, ibm, m)| (ctx.upload_mesh(&data), ibm, m)).collect()
}

/// Adds a character's skinned meshes, posed, to a scene.
pub fn add_meshes(scene: &mut Scene, im: &Imported, pose: &[Transform], uploaded: &[UploadedMesh]) {
    add_faced_meshes(scene, im, pose, uploaded, (&retarget_core::io::gltf::MorphWeights::default(), 0));
}

/// [`add_meshes`] with morph-target weights per morph key (a face's shapes): frame `frame` of
/// `weights` (0 for a single set; past the last frame, the last).
pub fn add_faced_meshes(
    scene: &mut Scene,
    im: &Imported,
    pose: &[Transform],
    uploaded: &[UploadedMesh],
    (weights, frame): (&retarget_core::io::gltf::MorphWeights, usize),
) {
    for (mesh, ibm, source) in uploaded {
        let w = source
            .and_then(|m| weights.meshes.iter().find(|(wm, _, _)| *wm == m))
            .filter(|(_, n, w)| *n > 0 && w.len() >= *n)
            .map_or(&[][..], |(_, n, w)| {
                let f = frame.min(w.len() / n - 1);
                &w[f * n..(f + 1) * n]
            });
        scene.add_morphed_mesh(mesh, skin_matrices(im, pose, ibm), w);
    }
}

/// Soft contact shadows under the feet (ankles and toes of `map`), darker and tighter the
/// closer each is to the floor, so floating and sinking show at a glance.
pub fn add_foot_shadows(scene: &mut Scene, positions: &[Vec3], map: &JointMap, floor: f32) {
    let j = |b: &str| mapping::bone(b).and_then(|b| map.get(b)).filter(|&j| j < positions.len());
    let leg = match (j("leftUpperLeg"), j("leftLowerLeg"), j("leftFoot")) {
        (Some(u), Some(k), Some(f)) => positions[u].distance(positions[k]) + positions[k].distance(positions[f]),
        _ => return,
    };
    // A soft lit patch of floor under the character, so the shadows read on a dark background.
    if let (Some(l), Some(r)) = (j("leftFoot"), j("rightFoot")) {
        let mid = (positions[l] + positions[r]) * 0.5;
        scene.add_shadow(Vec3::new(mid.x, floor, mid.z), 2.2 * leg, [0.36, 0.38, 0.43, 0.55]);
    }
    for b in ["leftFoot", "rightFoot", "leftToes", "rightToes"] {
        let Some(f) = j(b) else { continue };
        let p = positions[f];
        let h = ((p.y - floor) / (0.35 * leg)).clamp(0.0, 1.0);
        let alpha = 0.55 * (1.0 - h);
        if alpha > 0.01 {
            let radius = leg * (0.14 + 0.1 * h);
            scene.add_shadow(Vec3::new(p.x, floor + 0.001 * leg, p.z), radius, [0.0, 0.0, 0.0, alpha]);
        }
    }
}

/// World (Y-up metres) positions of every joint of `im` for a pose.
pub fn world_positions(im: &Imported, pose: &[Transform]) -> Vec<Vec3> {
    let n = im.skeleton.len();
    let (mut r, mut p, mut s) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
    world_fk(&im.skeleton, pose, world_from_model(&im.frame), im.frame.metres_per_unit, &mut r, &mut p, &mut s);
    p
}

fn pose_at(im: &Imported, clip: Option<&retarget_core::Clip>, frame: usize) -> Vec<Transform> {
    let mut local = im.skeleton.rest_local().to_vec();
    if let Some(c) = clip {
        c.sample(&im.skeleton, c.frame_time(frame.min(c.frame_count().saturating_sub(1))), &mut local);
    }
    local
}

fn centroid(points: &[Vec3]) -> Vec3 {
    points.iter().copied().sum::<Vec3>() / points.len().max(1) as f32
}

fn floor_of(points: &[Vec3]) -> f32 {
    points.iter().map(|p| p.y).fold(f32::INFINITY, f32::min)
}

/// The corners of a box around the head (as large as the neck is long, and holding the joints
/// that hang from the head), for the face close-up; `None` without a mapped head.
fn face_box(im: &Imported, map: &JointMap, p: &[Vec3]) -> Option<Vec<Vec3>> {
    let head = mapping::bone("head").and_then(|b| map.get(b)).filter(|&h| h < p.len())?;
    let below = mapping::bone("neck").or(mapping::bone("upperChest")).and_then(|b| map.get(b)).filter(|&j| j < p.len());
    let neck = below.map_or(0.1, |n| p[n].distance(p[head]));
    let mut reach = neck.max(0.05);
    for (j, q) in p.iter().enumerate() {
        if std::iter::successors(Some(j), |&k| im.skeleton.parent(k)).any(|k| k == head) {
            reach = reach.max(q.distance(p[head]));
        }
    }
    // The face is a little above and in front of the head joint.
    let c = p[head] + Vec3::Y * reach * 0.4;
    let r = reach * 0.9;
    Some([-1.0f32, 1.0].iter().flat_map(|&x| [-1.0f32, 1.0].map(move |y| c + Vec3::new(x * r, y * r, 0.0))).collect())
}

fn framed(preset: ViewPreset, points: &[Vec3], rect: [u32; 4]) -> View {
    let mut camera = preset.camera();
    camera.frame_all(points);
    View { camera, rect }
}

/// Encodes and writes a PNG atomically.
fn write_png(path: &Path, img: &retarget_renderer::RgbaImage) -> Result<(), String> {
    let buf = image::RgbaImage::from_raw(img.width, img.height, img.pixels.clone()).ok_or("image size mismatch")?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    buf.write_to(&mut bytes, image::ImageFormat::Png).map_err(|e| e.to_string())?;
    crate::save::write_atomic(path, bytes.get_ref()).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// What to render.
pub struct RenderRequest<'a> {
    /// Output PNG.
    pub out: &'a Path,
    /// Width and height.
    pub size: (u32, u32),
    /// Camera preset.
    pub view: ViewPreset,
    /// Frame of the clip.
    pub frame: usize,
    /// Skeletons only, no meshes.
    pub skeleton_only: bool,
    /// Face shapes to show and their weights (canonical names: `aa`, `blink`, `happy`, …).
    pub face: &'a [(String, f32)],
}

/// The morph weights and the pose (its jaw opened) that show `shapes` on a character through its
/// automatic face map.
///
/// # Errors
/// A name that is no canonical face shape, or one the character cannot make.
pub fn face_pose(
    im: &Imported,
    map: &JointMap,
    pose: &[Transform],
    shapes: &[(String, f32)],
) -> Result<(retarget_core::io::gltf::MorphWeights, Vec<Transform>), String> {
    use retarget_core::face::{self, animate, speech::FaceCurves};
    let mut pose = pose.to_vec();
    if shapes.is_empty() {
        return Ok((retarget_core::io::gltf::MorphWeights::default(), pose));
    }
    let (sources, face_map) = face::face_map_of(im, map);
    let mut curves = FaceCurves { fps: 1.0, frames: 1, curves: Vec::new() };
    for (name, w) in shapes {
        let Some(shape) = face::face_shape(name) else {
            let known: Vec<&str> = face::FACE_SHAPES.iter().map(|s| s.name).collect();
            return Err(format!("{name:?} is not a face shape (known: {})", known.join(", ")));
        };
        if face_map.get(shape.name).is_none() {
            return Err(format!("the character cannot make {name:?}: {}", face_map.summary));
        }
        curves.curves.push((shape.name, vec![*w]));
    }
    let anim = animate::animate(&curves, &face_map, &sources);
    if let (Some(jaw), Some(opening)) = (sources.jaw, anim.jaw.as_deref()) {
        animate::open_jaw(&im.skeleton, &im.frame, jaw, opening, std::slice::from_mut(&mut pose));
    }
    Ok((anim.morphs, pose))
}

/// `NAME=WEIGHT` (weight 0 to 1; `NAME` alone is 1).
///
/// # Errors
/// A weight that is not a number in 0..=1.
pub fn parse_face(s: &str) -> Result<(String, f32), String> {
    let (name, w) = s.split_once('=').unwrap_or((s, "1"));
    match w.trim().parse::<f32>() {
        Ok(w) if (0.0..=1.0).contains(&w) => Ok((name.trim().to_string(), w)),
        _ => Err(format!("{s:?}: the weight is not a number from 0 to 1")),
    }
}

/// Renders one file at a frame of a clip (or its rest pose).
pub fn render_file(
    ctx: &RenderContext,
    im: &Imported,
    clip: Option<&retarget_core::Clip>,
    req: &RenderRequest<'_>,
) -> Result<(), String> {
    let pose = pose_at(im, clip, req.frame);
    render_pose(ctx, im, &pose, &[], &[], req)
}

/// Renders a character in a given local pose, with marker spheres (targets of a gaze or a
/// reach) drawn as discs and kept in the frame.
pub fn render_pose(
    ctx: &RenderContext,
    im: &Imported,
    pose: &[Transform],
    markers: &[Vec3],
    rays: &[(Vec3, Vec3)],
    req: &RenderRequest<'_>,
) -> Result<(), String> {
    let map = JointMap::from_report(&mapping::auto_map_imported(im));
    let (morphs, pose) = face_pose(im, &map, pose, req.face)?;
    let pose = pose.as_slice();
    let p = world_positions(im, pose);
    let floor = floor_of(&p);
    let mut scene = Scene::default();
    let center = centroid(&p);
    scene.add_grid(Vec3::new(center.x, floor, center.z), 1.5, 0.25, floor, GRID);
    if !req.skeleton_only {
        let uploaded = upload(ctx, im);
        add_faced_meshes(&mut scene, im, pose, &uploaded, (&morphs, 0));
    }
    add_foot_shadows(&mut scene, &p, &map, floor);
    if req.view != ViewPreset::Face || req.skeleton_only {
        scene.add_skeleton(&p, im.skeleton.parents(), &SkeletonStyle::default());
    }
    for m in markers {
        scene.add_disc(*m, 7.0, MARKER);
    }
    for (a, b) in rays {
        scene.add_polyline(&[*a, *b], 2.0, MARKER);
    }
    let mut framed_points = p.clone();
    framed_points.extend_from_slice(markers);
    if !req.skeleton_only {
        crate::framing::MeshBoxes::of(im).add_corners(im, pose, &mut framed_points);
    }
    if req.view == ViewPreset::Face {
        framed_points = face_box(im, &map, &p).unwrap_or(framed_points);
    }
    let view = framed(req.view, &framed_points, [0, 0, req.size.0, req.size.1]);
    let img = ctx.render_to_image(&[(&scene, view)], req.size.0, req.size.1, BACKGROUND).map_err(|e| e.to_string())?;
    write_png(req.out, &img)
}

/// Renders source (left) and retargeted target (right) at a frame, with the feet's paths over
/// the whole clip: the source's (grey), the target's without foot-plant enforcement (red), the
/// final one (green), and the source's contacts as markers.
#[allow(clippy::too_many_arguments)]
pub fn render_pair(
    ctx: &RenderContext,
    src: &Imported,
    sm: &JointMap,
    tgt: &Imported,
    tm: &JointMap,
    clip: &retarget_core::Clip,
    req: &RenderRequest<'_>,
) -> Result<(), String> {
    let build = |fp: bool| {
        Retargeter::new(
            (&src.skeleton, &src.frame, sm),
            (&tgt.skeleton, &tgt.frame, tm),
            RetargetOptions { foot_plant: fp, ..Default::default() },
        )
        .map_err(|e| e.to_string())
    };
    let (rt, rt0) = (build(true)?, build(false)?);
    let final_poses = retarget::bake_poses(&rt, &src.skeleton, clip, &tgt.skeleton, sm, tm);
    let raw_poses = retarget::bake_poses(&rt0, &src.skeleton, clip, &tgt.skeleton, sm, tm);
    let frame = req.frame.min(final_poses.len().saturating_sub(1));
    let feet = |m: &JointMap| -> Vec<usize> {
        ["leftFoot", "rightFoot"].iter().filter_map(|b| mapping::bone(b).and_then(|b| m.get(b))).collect()
    };
    let (sf, tf) = (feet(sm), feet(tm));
    let frames = clip.frame_count();
    let src_world: Vec<Vec<Vec3>> = (0..frames).map(|f| world_positions(src, &pose_at(src, Some(clip), f))).collect();
    let final_world: Vec<Vec<Vec3>> = final_poses.iter().map(|p| world_positions(tgt, p)).collect();
    let raw_world: Vec<Vec<Vec3>> = raw_poses.iter().map(|p| world_positions(tgt, p)).collect();
    let (w, h) = req.size;
    let half = w / 2;
    // Left: the source with its foot paths and contacts.
    let mut left = Scene::default();
    let sp = &src_world[frame.min(frames.saturating_sub(1))];
    let src_pose = pose_at(src, Some(clip), frame);
    let s_floor = floor_of(sp);
    let sc = centroid(sp);
    left.add_grid(Vec3::new(sc.x, s_floor, sc.z), 2.0, 0.25, s_floor, GRID);
    let (src_len, _) = rt.leg_lengths();
    for &f in &sf {
        let path: Vec<Vec3> = src_world.iter().map(|p| p[f]).collect();
        left.add_polyline(&path, 2.0, SOURCE_PATH);
        let contacts = retarget::footplant::detect_contacts(&path, src_len, clip.frame_period());
        for (k, c) in contacts.iter().enumerate() {
            if *c && k % 4 == 0 {
                left.add_disc(path[k], 2.5, CONTACT);
            }
        }
    }
    left.add_skeleton(sp, src.skeleton.parents(), &SkeletonStyle::default());
    // Right: the target, its raw and final foot paths.
    let mut right = Scene::default();
    let tp = &final_world[frame];
    let t_floor = tf.iter().flat_map(|&f| final_world.iter().map(move |p| p[f].y)).fold(floor_of(tp), f32::min);
    let tc = centroid(tp);
    right.add_grid(Vec3::new(tc.x, t_floor, tc.z), 2.0, 0.25, t_floor, GRID);
    for &f in &tf {
        right.add_polyline(&raw_world.iter().map(|p| p[f]).collect::<Vec<_>>(), 2.0, RAW_PATH);
        right.add_polyline(&final_world.iter().map(|p| p[f]).collect::<Vec<_>>(), 2.5, FINAL_PATH);
    }
    if !req.skeleton_only {
        add_meshes(&mut right, tgt, &final_poses[frame], &upload(ctx, tgt));
        add_meshes(&mut left, src, &src_pose, &upload(ctx, src));
    }
    add_foot_shadows(&mut right, tp, tm, t_floor);
    add_foot_shadows(&mut left, sp, sm, s_floor);
    right.add_skeleton(tp, tgt.skeleton.parents(), &SkeletonStyle::default());
    let mut left_pts: Vec<Vec3> = sp.clone();
    left_pts.extend(sf.iter().flat_map(|&f| src_world.iter().map(move |p| p[f])));
    let mut right_pts: Vec<Vec3> = tp.clone();
    right_pts.extend(tf.iter().flat_map(|&f| final_world.iter().map(move |p| p[f])));
    if !req.skeleton_only {
        use crate::framing::MeshBoxes;
        MeshBoxes::of(src).add_corners(src, &src_pose, &mut left_pts);
        MeshBoxes::of(tgt).add_corners(tgt, &final_poses[frame], &mut right_pts);
    }
    let lv = framed(req.view, &left_pts, [0, 0, half, h]);
    let rv = framed(req.view, &right_pts, [half, 0, w - half, h]);
    let img = ctx.render_to_image(&[(&left, lv), (&right, rv)], w, h, BACKGROUND).map_err(|e| e.to_string())?;
    write_png(req.out, &img)
}

/// Parses `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s.split_once(['x', 'X']).ok_or_else(|| format!("size {s:?} is not WxH"))?;
    let w: u32 = a.trim().parse().map_err(|_| format!("width {a:?} is not a number"))?;
    let h: u32 = b.trim().parse().map_err(|_| format!("height {b:?} is not a number"))?;
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!("size {w}x{h} must be between 16 and 8192 on each side"));
    }
    Ok((w, h))
}
