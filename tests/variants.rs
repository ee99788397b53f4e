//! Metamorphic variants of an imported character: the same body renamed, reordered, turned,
//! scaled, mirrored, with twist joints inserted or an armature node above it. Each variant knows
//! which original joint each of its joints is, so a mapping of the variant can be read back in the
//! original's joints and compared.

use glam::{Quat, Vec3};
use retarget_core::{
    Clip, Imported, RawSkeleton, Skeleton, Transform,
    frame::Axis,
    mapping::{self, JointMap},
    motion::{JointTrack, Track},
};

/// A variant and how to read its answers back.
pub struct Variant {
    /// What was changed, for messages.
    pub name: &'static str,
    /// The changed character.
    pub imported: Imported,
    /// For every joint of the variant, the original joint it is (`None`: a joint the variant added).
    pub origin: Vec<Option<usize>>,
    /// Left and right exchanged (the map must swap with them).
    pub mirrored: bool,
}

/// How a variant changes one joint's rest and keys: the original joint index and the raw joint.
type JointEdit<'a> = &'a dyn Fn(usize, &mut Transform);

/// How a variant changes a key of an original joint (a translation or a rotation).
type KeyEdit<'a> = &'a dyn Fn(usize, Option<&mut Vec3>, Option<&mut Quat>);

/// Rebuilds `im` with `raw`, where `raw_origin[r]` is the original joint raw joint `r` stands for;
/// every original track follows its joint, its values passed through `key` (translation,
/// rotation) with the original joint index.
fn rebuild(
    im: &Imported,
    raw: &RawSkeleton,
    raw_origin: &[Option<usize>],
    key: KeyEdit<'_>,
) -> (Imported, Vec<Option<usize>>) {
    let (skeleton, raw_to_new) = Skeleton::from_raw(raw).expect("valid variant skeleton");
    let mut origin = vec![None; skeleton.len()];
    let mut old_to_new = vec![usize::MAX; im.skeleton.len()];
    for (r, o) in raw_origin.iter().enumerate() {
        if let Some(o) = *o {
            origin[raw_to_new[r]] = Some(o);
            old_to_new[o] = raw_to_new[r];
        }
    }
    let clips = im
        .clips
        .iter()
        .map(|c| {
            let tracks = c
                .tracks()
                .iter()
                .filter(|t| old_to_new[t.joint] != usize::MAX)
                .map(|t| {
                    let old = t.joint;
                    JointTrack {
                        joint: old_to_new[old],
                        translation: t.translation.as_ref().map(|tr| {
                            map_vec3(tr, |mut v| {
                                key(old, Some(&mut v), None);
                                v
                            })
                        }),
                        rotation: t.rotation.as_ref().map(|tr| {
                            map_quat(tr, |mut q| {
                                key(old, None, Some(&mut q));
                                q
                            })
                        }),
                        scale: t.scale.clone(),
                    }
                })
                .collect();
            Clip::with_frame_period(c.name(), c.frame_period(), tracks, skeleton.len()).expect("valid variant clip")
        })
        .collect();
    let mut out = im.clone();
    out.skeleton = skeleton;
    out.clips = clips;
    out.gltf = None;
    out.humanoid = None;
    out.added_root = None;
    (out, origin)
}

fn map_vec3(t: &Track<Vec3>, f: impl Fn(Vec3) -> Vec3) -> Track<Vec3> {
    let values = (0..t.value_count()).map(|i| f(t.value(i))).collect();
    Track::new(t.times().to_vec(), values, t.interpolation()).expect("valid variant track")
}

fn map_quat(t: &Track<Quat>, f: impl Fn(Quat) -> Quat) -> Track<Quat> {
    let values = (0..t.value_count()).map(|i| f(t.value(i))).collect();
    Track::new(t.times().to_vec(), values, t.interpolation()).expect("valid variant track")
}

/// The original with its table and glTF document left out: what the geometry alone maps.
#[must_use]
pub fn bare(im: &Imported) -> Imported {
    let mut out = im.clone();
    out.gltf = None;
    out.humanoid = None;
    out
}

/// Every joint's rest and keys changed by `edit` (same joints, same order).
fn edited(im: &Imported, name: &'static str, edit: JointEdit<'_>, end_site: &dyn Fn(usize, Vec3) -> Vec3) -> Variant {
    let mut raw = im.skeleton.to_raw();
    for (j, r) in raw.joints.iter_mut().enumerate() {
        edit(j, &mut r.rest);
        r.end_site = r.end_site.map(|e| end_site(j, e));
    }
    let ids: Vec<Option<usize>> = (0..raw.joints.len()).map(Some).collect();
    let key = |j: usize, v: Option<&mut Vec3>, q: Option<&mut Quat>| {
        let mut t = Transform::IDENTITY;
        if let Some(v) = v {
            t.translation = *v;
            t.rotation = im.skeleton.rest_local()[j].rotation;
            edit(j, &mut t);
            *v = t.translation;
        }
        if let Some(q) = q {
            t.translation = im.skeleton.rest_local()[j].translation;
            t.rotation = *q;
            edit(j, &mut t);
            *q = t.rotation;
        }
    };
    let (imported, origin) = rebuild(im, &raw, &ids, &key);
    Variant { name, imported, origin, mirrored: false }
}

/// Every joint renamed by `name_of(index, name)` (same joints, same order; a name the renaming
/// repeats gets `_` appended until it is unique).
#[must_use]
pub fn names_changed(im: &Imported, what: &'static str, name_of: &dyn Fn(usize, &str) -> String) -> Variant {
    let mut raw = im.skeleton.to_raw();
    let mut seen = std::collections::HashSet::new();
    for (i, j) in raw.joints.iter_mut().enumerate() {
        j.name = name_of(i, &j.name);
        while !seen.insert(j.name.clone()) {
            j.name.push('_');
        }
    }
    let ids: Vec<Option<usize>> = (0..raw.joints.len()).map(Some).collect();
    let (imported, origin) = rebuild(im, &raw, &ids, &|_, _, _| {});
    Variant { name: what, imported, origin, mirrored: false }
}

/// Every joint renamed `j0..jN`.
#[must_use]
pub fn renamed(im: &Imported) -> Variant {
    names_changed(im, "renamed j0..jN", &|i, _| format!("j{i}"))
}

/// The joints listed in `order` (`order[k]` is the original joint listed k-th), so the
/// depth-first rebuild visits children in another order; names and transforms unchanged. Joints
/// left out of `order` (with their subtrees) are dropped.
#[must_use]
pub fn reordered(im: &Imported, what: &'static str, order: &[usize]) -> Variant {
    let old = im.skeleton.to_raw();
    let mut old_to_raw = vec![0; old.joints.len()];
    for (r, &o) in order.iter().enumerate() {
        old_to_raw[o] = r;
    }
    let joints = order
        .iter()
        .map(|&o| {
            let mut j = old.joints[o].clone();
            j.parent = j.parent.map(|p| old_to_raw[p]);
            j
        })
        .collect();
    let raw_origin: Vec<Option<usize>> = order.iter().map(|&o| Some(o)).collect();
    let (imported, origin) = rebuild(im, &RawSkeleton { joints }, &raw_origin, &|_, _, _| {});
    Variant { name: what, imported, origin, mirrored: false }
}

/// Every joint's children listed in reverse order.
#[must_use]
pub fn siblings_reversed(im: &Imported) -> Variant {
    let n = im.skeleton.len();
    let mut children = vec![Vec::new(); n];
    let mut roots = Vec::new();
    for j in 0..n {
        match im.skeleton.parent(j) {
            Some(p) => children[p].push(j),
            None => roots.push(j),
        }
    }
    // Depth first, children in reverse.
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<usize> = roots;
    while let Some(j) = stack.pop() {
        order.push(j);
        stack.extend(children[j].iter().copied());
    }
    reordered(im, "siblings reversed", &order)
}

/// The whole character turned by `r` about the origin (the root's rest and keys), its declared
/// axes turned with it when `axes` is set.
fn turned(im: &Imported, name: &'static str, r: Quat, axes: bool) -> Variant {
    let root_edit = |j: usize, t: &mut Transform| {
        if im.skeleton.parent(j).is_none() {
            t.translation = r * t.translation;
            t.rotation = (r * t.rotation).normalize();
        }
    };
    let mut v = edited(im, name, &root_edit, &|_, e| e);
    if axes {
        let snap = |a: Axis| nearest_axis(r * a.vector());
        v.imported.frame.up = snap(im.frame.up);
        v.imported.frame.forward = snap(im.frame.forward);
    }
    v
}

fn nearest_axis(v: Vec3) -> Axis {
    let i = (0..3).max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs())).unwrap_or(1);
    Axis::from_index(i, v[i] >= 0.0)
}

/// Turned to Z-up (as a Z-up file would store it and say so).
#[must_use]
pub fn z_up(im: &Imported) -> Variant {
    let up = im.frame.up.vector();
    turned(im, "turned to Z-up", Quat::from_rotation_arc(up, Vec3::Z), true)
}

/// Turned half round about up, so it faces the other way, as a file whose convention faces the
/// other way says (VRM 0.x faces -Z): a stick figure without toes or bent knees has nothing else
/// to say which way it faces.
#[must_use]
pub fn facing_back(im: &Imported) -> Variant {
    turned(im, "turned to face the other way", Quat::from_axis_angle(im.frame.up.vector(), std::f32::consts::PI), true)
}

/// Every length times `s`.
#[must_use]
pub fn scaled(im: &Imported, s: f32, name: &'static str) -> Variant {
    let mut v = edited(im, name, &|_, t: &mut Transform| t.translation *= s, &|_, e| e * s);
    // Its height in its own units, and the same body in metres.
    v.imported.frame.height *= s;
    v.imported.frame.metres_per_unit /= s;
    v
}

/// X negated (a mirror image) with left and right exchanged in every name.
#[must_use]
pub fn mirrored(im: &Imported) -> Variant {
    let m = |t: &mut Transform| {
        t.translation.x = -t.translation.x;
        let q = t.rotation;
        t.rotation = Quat::from_xyzw(q.x, -q.y, -q.z, q.w);
    };
    let mut v = edited(im, "mirrored (X negated, sides renamed)", &|_, t: &mut Transform| m(t), &|_, e| {
        Vec3::new(-e.x, e.y, e.z)
    });
    v.imported = names_changed(&v.imported, v.name, &|_, name| crate::swap_side_name(name)).imported;
    let flip = |a: Axis| if a.index() == 0 { Axis::from_index(0, a.vector().x < 0.0) } else { a };
    v.imported.frame.up = flip(im.frame.up);
    v.imported.frame.forward = flip(im.frame.forward);
    v.mirrored = true;
    v
}

/// A twist joint inserted halfway along each upper arm, forearm, thigh and shin the original
/// map found (the lower joint re-parented to it).
#[must_use]
pub fn twists_inserted(im: &Imported, map: &JointMap) -> Variant {
    let mut raw = im.skeleton.to_raw();
    let mut raw_origin: Vec<Option<usize>> = (0..raw.joints.len()).map(Some).collect();
    let limbs = [
        ("leftUpperArm", "leftLowerArm"),
        ("leftLowerArm", "leftHand"),
        ("rightUpperArm", "rightLowerArm"),
        ("rightLowerArm", "rightHand"),
        ("leftUpperLeg", "leftLowerLeg"),
        ("rightUpperLeg", "rightLowerLeg"),
    ];
    let mut halved = Vec::new();
    for (upper, lower) in limbs {
        let (Some(u), Some(l)) =
            (mapping::bone(upper).and_then(|b| map.get(b)), mapping::bone(lower).and_then(|b| map.get(b)))
        else {
            continue;
        };
        if raw.joints[l].parent != Some(u) {
            continue;
        }
        let mut rest = Transform::IDENTITY;
        rest.translation = raw.joints[l].rest.translation * 0.5;
        let mut name = format!("{}_twist", raw.joints[u].name);
        while raw.joints.iter().any(|j| j.name == name) {
            name.push('_');
        }
        raw.joints.push(retarget_core::skeleton::RawJoint::new(name, Some(u), rest));
        raw_origin.push(None);
        let t = raw.joints.len() - 1;
        raw.joints[l].parent = Some(t);
        raw.joints[l].rest.translation *= 0.5;
        halved.push(l);
    }
    let key = |j: usize, v: Option<&mut Vec3>, _: Option<&mut Quat>| {
        if let Some(v) = v
            && halved.contains(&j)
        {
            *v *= 0.5;
        }
    };
    let (imported, origin) = rebuild(im, &raw, &raw_origin, &key);
    Variant { name: "twist joints inserted mid-limb", imported, origin, mirrored: false }
}

/// An `Armature` node above the root.
#[must_use]
pub fn under_armature(im: &Imported) -> Variant {
    let mut raw = im.skeleton.to_raw();
    let n = raw.joints.len();
    for j in &mut raw.joints {
        j.parent = Some(j.parent.unwrap_or(n));
    }
    let mut name = "Armature".to_string();
    while raw.joints.iter().any(|j| j.name == name) {
        name.push('_');
    }
    raw.joints.push(retarget_core::skeleton::RawJoint::new(name, None, Transform::IDENTITY));
    let mut raw_origin: Vec<Option<usize>> = (0..n).map(Some).collect();
    raw_origin.push(None);
    let (imported, origin) = rebuild(im, &raw, &raw_origin, &|_, _, _| {});
    Variant { name: "an armature node above the root", imported, origin, mirrored: false }
}

/// The subtree of joint `root` removed (an arm or a leg cut off at `root`); skins and meshes
/// are left out, since they bind the removed joints.
#[must_use]
pub fn without(im: &Imported, root: usize, name: &'static str) -> Variant {
    let s = &im.skeleton;
    let kept: Vec<usize> =
        (0..s.len()).filter(|&j| !std::iter::successors(Some(j), |&k| s.parent(k)).any(|k| k == root)).collect();
    let mut v = reordered(im, name, &kept);
    v.imported.skins.clear();
    v.imported.meshes.clear();
    v
}

/// Every variant the metamorphic test runs (twists need the original's map).
#[must_use]
pub fn all(im: &Imported, map: &JointMap) -> Vec<Variant> {
    vec![
        renamed(im),
        siblings_reversed(im),
        z_up(im),
        facing_back(im),
        scaled(im, 0.01, "scaled x0.01"),
        scaled(im, 100.0, "scaled x100"),
        mirrored(im),
        twists_inserted(im, map),
        under_armature(im),
    ]
}

/// The clip turned by `angle` (radians) about the file's up axis, through the origin: the root's
/// keys turned, the rest pose left as it is (a take that starts facing elsewhere than the rest).
#[must_use]
pub fn clip_yawed(im: &Imported, angle: f32) -> Variant {
    let r = Quat::from_axis_angle(im.frame.up.vector(), angle);
    let raw = im.skeleton.to_raw();
    let ids: Vec<Option<usize>> = (0..raw.joints.len()).map(Some).collect();
    let key = |j: usize, v: Option<&mut Vec3>, q: Option<&mut Quat>| {
        if im.skeleton.parent(j).is_some() {
            return;
        }
        if let Some(v) = v {
            *v = r * *v;
        }
        if let Some(q) = q {
            *q = (r * *q).normalize();
        }
    };
    let (imported, origin) = rebuild(im, &raw, &ids, &key);
    Variant { name: "clip turned about up", imported, origin, mirrored: false }
}
