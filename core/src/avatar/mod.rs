//! Characters and clips for VRM apps: [`export_vrm`] writes a character as a VRM 1.0 avatar,
//! [`export_vrma`] its clips as VRM Animation (`vrma.rs`).
//!
//! Any humanoid character written as a VRM 1.0 avatar: a GLB with `VRMC_vrm` whose humanoid
//! table is our joint map, whose meta carries the licence the user gives, and whose rest pose is
//! what VRM 1.0 asks for: a T-pose, facing +Z, Y up, in metres, standing where it stood.
//!
//! ```text
//! Imported + JointMap --t_pose--> joint-local T-pose (the canonical rest retargeted onto it)
//!   --io::gltf::build(rest = T-pose)--> glTF JSON + bin
//!   --frame_root: one scene root turns (up, forward, unit) into (+Y, +Z, metres)
//!   --rebind: meshes skinned into the T-pose, inverse bind matrices from it
//!   --VRMC_vrm { specVersion 1.0, meta, humanoid.humanBones }--> GLB
//! ```
//! The T-pose comes from the retargeter itself: the canonical skeleton (a T-pose, +Z, metres)
//! standing still, moved onto the character, turns every mapped limb to the canonical's
//! direction and leaves the rest of the rig as it was; the hips are then moved along up so the
//! lowest joint stays at its rest height. The skinned meshes are then skinned once into that pose
//! and bound there (`io::gltf::rebind`), so the bind pose is the T-pose too, for readers that
//! take their rest from the inverse bind matrices.

mod vrma;

pub use vrma::export_vrma;

use glam::{Quat, Vec3};
use serde_json::{Value, json};

use crate::{
    Imported,
    io::gltf::{ExportError, build, rebind},
    mapping::{HUMANOID, JointMap, bone},
    math::Transform,
    retarget::{self, RetargetOptions, Retargeter},
};

/// The licence and authorship of an avatar, as VRM 1.0's `meta` holds them. Defaults are VRM's
/// most restrictive choices: only the author may use it, no redistribution or modification,
/// personal non-profit use, credit required.
#[derive(Clone, Debug, PartialEq)]
pub struct VrmMeta {
    /// The avatar's name (`title=`).
    pub name: String,
    /// Its authors, at least one (`author=`, several separated by `;`).
    pub authors: Vec<String>,
    /// Version of the avatar (`version=`).
    pub version: Option<String>,
    /// Copyright line (`copyright=`).
    pub copyright: Option<String>,
    /// How to reach the author (`contact=`).
    pub contact: Option<String>,
    /// References, such as where the character came from (`reference=`, `;`-separated).
    pub references: Vec<String>,
    /// A licence beside VRM's own (`license=` URL: CC0, CC-BY, ...; `otherLicenseUrl`).
    pub other_license_url: Option<String>,
    /// `onlyAuthor`, `onlySeparatelyLicensedPerson` or `everyone` (`avatarPermission=`).
    pub avatar_permission: String,
    /// `personalNonProfit`, `personalProfit` or `corporation` (`commercialUsage=`).
    pub commercial_usage: String,
    /// `required` or `unnecessary` (`creditNotation=`).
    pub credit_notation: String,
    /// `prohibited`, `allowModification` or `allowModificationRedistribution` (`modification=`).
    pub modification: String,
    /// `allowRedistribution=`.
    pub allow_redistribution: bool,
    /// `allowExcessivelyViolentUsage=`.
    pub allow_violent: bool,
    /// `allowExcessivelySexualUsage=`.
    pub allow_sexual: bool,
    /// `allowPoliticalOrReligiousUsage=`.
    pub allow_political: bool,
    /// `allowAntisocialOrHateUsage=`.
    pub allow_antisocial: bool,
}

impl Default for VrmMeta {
    fn default() -> Self {
        Self {
            name: "avatar".into(),
            authors: vec!["unknown".into()],
            version: None,
            copyright: None,
            contact: None,
            references: Vec::new(),
            other_license_url: None,
            avatar_permission: "onlyAuthor".into(),
            commercial_usage: "personalNonProfit".into(),
            credit_notation: "required".into(),
            modification: "prohibited".into(),
            allow_redistribution: false,
            allow_violent: false,
            allow_sexual: false,
            allow_political: false,
            allow_antisocial: false,
        }
    }
}

/// The `key=value` names [`VrmMeta::set`] takes.
pub const META_KEYS: &[&str] = &[
    "title",
    "author",
    "version",
    "copyright",
    "contact",
    "reference",
    "license",
    "avatarPermission",
    "commercialUsage",
    "creditNotation",
    "modification",
    "allowRedistribution",
    "allowExcessivelyViolentUsage",
    "allowExcessivelySexualUsage",
    "allowPoliticalOrReligiousUsage",
    "allowAntisocialOrHateUsage",
];

impl VrmMeta {
    /// Sets one field from `key=value` (keys as [`META_KEYS`]; enumerations checked against
    /// VRM 1.0's values).
    ///
    /// # Errors
    /// An unknown key, or a value the field does not take.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        let choose = |allowed: &[&str]| -> Result<String, String> {
            allowed
                .iter()
                .find(|a| a.eq_ignore_ascii_case(value))
                .map(|a| (*a).to_string())
                .ok_or_else(|| format!("{key}={value:?}: use one of {}", allowed.join(", ")))
        };
        let flag = || -> Result<bool, String> {
            match value.to_ascii_lowercase().as_str() {
                "true" | "yes" | "1" => Ok(true),
                "false" | "no" | "0" => Ok(false),
                _ => Err(format!("{key}={value:?}: use true or false")),
            }
        };
        let list = || value.split(';').map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect::<Vec<_>>();
        match key {
            "title" | "name" => self.name = value.to_string(),
            "author" | "authors" => {
                self.authors = list();
                if self.authors.is_empty() {
                    return Err("author=: give at least one author".into());
                }
            }
            "version" => self.version = Some(value.to_string()),
            "copyright" => self.copyright = Some(value.to_string()),
            "contact" => self.contact = Some(value.to_string()),
            "reference" | "references" => self.references = list(),
            "license" | "otherLicenseUrl" => self.other_license_url = Some(value.to_string()),
            "avatarPermission" => {
                self.avatar_permission = choose(&["onlyAuthor", "onlySeparatelyLicensedPerson", "everyone"])?
            }
            "commercialUsage" => {
                self.commercial_usage = choose(&["personalNonProfit", "personalProfit", "corporation"])?
            }
            "creditNotation" => self.credit_notation = choose(&["required", "unnecessary"])?,
            "modification" => {
                self.modification = choose(&["prohibited", "allowModification", "allowModificationRedistribution"])?;
            }
            "allowRedistribution" => self.allow_redistribution = flag()?,
            "allowExcessivelyViolentUsage" => self.allow_violent = flag()?,
            "allowExcessivelySexualUsage" => self.allow_sexual = flag()?,
            "allowPoliticalOrReligiousUsage" => self.allow_political = flag()?,
            "allowAntisocialOrHateUsage" => self.allow_antisocial = flag()?,
            _ => return Err(format!("unknown meta key {key:?} (use {})", META_KEYS.join(", "))),
        }
        Ok(())
    }

    /// VRM 1.0's `meta` object.
    #[must_use]
    pub fn to_json(&self) -> Value {
        let mut m = json!({
            "name": self.name,
            "authors": self.authors,
            "licenseUrl": "https://vrm.dev/licenses/1.0/",
            "avatarPermission": self.avatar_permission,
            "allowExcessivelyViolentUsage": self.allow_violent,
            "allowExcessivelySexualUsage": self.allow_sexual,
            "commercialUsage": self.commercial_usage,
            "allowPoliticalOrReligiousUsage": self.allow_political,
            "allowAntisocialOrHateUsage": self.allow_antisocial,
            "creditNotation": self.credit_notation,
            "allowRedistribution": self.allow_redistribution,
            "modification": self.modification,
        });
        for (k, v) in [
            ("version", &self.version),
            ("copyrightInformation", &self.copyright),
            ("contactInformation", &self.contact),
            ("otherLicenseUrl", &self.other_license_url),
        ] {
            if let Some(v) = v {
                m[k] = json!(v);
            }
        }
        if !self.references.is_empty() {
            m["references"] = json!(self.references);
        }
        m
    }
}

/// Why an avatar could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AvatarError {
    /// The map leaves out bones VRM 1.0 requires.
    #[error("the map has no {}, which VRM 1.0 requires", .0.join(", "))]
    MissingBones(Vec<String>),
    /// The T-pose could not be made (the map does not fit the skeleton).
    #[error("cannot pose the character: {0}")]
    Pose(String),
    /// Writing the GLB.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// Refuses a map that leaves out a bone VRM 1.0 requires, naming them.
fn require_bones(map: &JointMap) -> Result<(), AvatarError> {
    let missing = map.missing_required();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(AvatarError::MissingBones(missing.iter().map(|&b| HUMANOID[b].name.to_string()).collect()))
    }
}

/// The character's joint-local pose with its mapped limbs in the canonical T-pose (arms out
/// along the character's left/right axis, legs straight down, fingers straight), the rest of
/// the rig as in its rest pose, and the lowest joint at its rest height.
///
/// # Errors
/// The map leaves out bones the retargeter needs.
pub fn t_pose(imported: &Imported, map: &JointMap) -> Result<Vec<Transform>, AvatarError> {
    let canon = crate::canonical::skeleton();
    let mut canon_map = JointMap::default();
    for (b, def) in HUMANOID.iter().enumerate() {
        canon_map.joints[b] = canon.find(def.name);
    }
    let canon_frame = crate::io::detect_frame(&canon, None);
    let options = RetargetOptions { foot_plant: false, ..RetargetOptions::default() };
    let s = &imported.skeleton;
    let rt = Retargeter::new((&canon, &canon_frame, &canon_map), (s, &imported.frame, map), options)
        .map_err(|e| AvatarError::Pose(e.to_string()))?;
    let still = vec![canon.rest_local().to_vec(); 2];
    let clip =
        retarget::poses_to_clip("t-pose", 1.0 / 30.0, &canon, &still).map_err(|e| AvatarError::Pose(e.to_string()))?;
    let poses = retarget::bake_poses(&rt, &canon, &clip, s, &canon_map, map);
    let mut pose = poses.into_iter().next().ok_or_else(|| AvatarError::Pose("no frame".into()))?;
    // Straightened legs stand taller (or shorter): keep the lowest joint where it was.
    let up = retarget::facing_from_map(s, &imported.frame, map).up.vector();
    let lowest = |local: &[Transform]| {
        let mut m = vec![glam::Mat4::IDENTITY; s.len()];
        crate::pose::local_to_model(s, local, &mut m);
        m.iter().map(|x| x.w_axis.truncate().dot(up)).fold(f32::INFINITY, f32::min)
    };
    let dh = lowest(s.rest_local()) - lowest(&pose);
    if let Some(h) = bone("hips").and_then(|b| map.get(b))
        && dh.is_finite()
        && dh.abs() > 0.0
    {
        let parent = match s.parent(h) {
            Some(p) => {
                let mut m = vec![glam::Mat4::IDENTITY; s.len()];
                crate::pose::local_to_model(s, &pose, &mut m);
                m[p]
            }
            None => glam::Mat4::IDENTITY,
        };
        pose[h].translation += parent.inverse().transform_vector3(up * dh);
    }
    Ok(pose)
}

/// A written avatar and what the user should know about it.
#[derive(Clone, Debug)]
pub struct VrmAvatar {
    /// The `.vrm` file's bytes.
    pub bytes: Vec<u8>,
    /// Metres per file unit the avatar was written with.
    pub metres_per_unit: f32,
    /// Things changed on the way (a unit that made the character a giant, say).
    pub warnings: Vec<String>,
}

/// Heights (metres) outside which a humanoid's unit is taken to be wrong.
const PLAUSIBLE_HEIGHT_M: (f32, f32) = (0.25, 3.0);

/// Writes `imported` as a VRM 1.0 avatar with `map` as its humanoid table and `meta` as its
/// licence (see the module notes). A VRM 1.0 source keeps its expressions, lookAt and first-person
/// settings; a VRM 0.x source's old `VRM` extension is replaced.
///
/// # Errors
/// The map leaves out a required bone, or the document cannot be written.
pub fn export_vrm(imported: &Imported, map: &JointMap, meta: &VrmMeta) -> Result<VrmAvatar, AvatarError> {
    require_bones(map)?;
    let rest = t_pose(imported, map)?;
    let mut built = build(imported, &[], Some(&rest))?;
    let frame = retarget::facing_from_map(&imported.skeleton, &imported.frame, map);
    let turn = retarget::world_from_model(&frame);
    let mut warnings = Vec::new();
    let mut metres_per_unit = frame.metres_per_unit;
    let height = frame.height * metres_per_unit;
    if !(PLAUSIBLE_HEIGHT_M.0..=PLAUSIBLE_HEIGHT_M.1).contains(&height) {
        let (unit, mpu) = crate::frame::guess_unit(frame.height);
        warnings.push(format!(
            "the character is {height:.2} m tall in its file's unit ({}); it is written as {unit} ({:.2} m tall), as VRM apps expect a person's size in metres",
            frame.unit,
            frame.height * mpu
        ));
        metres_per_unit = mpu;
    }
    frame_root(&mut built.root, turn, metres_per_unit)?;
    rebind(&mut built)?;
    let obj = built.root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
    // An avatar is the character alone: the file's own clips were made for its old rest.
    obj.remove("animations");
    let node_count = obj.get("nodes").and_then(Value::as_array).map_or(0, Vec::len);
    let mut bones = serde_json::Map::new();
    for (b, def) in HUMANOID.iter().enumerate() {
        if let Some(&n) = map.get(b).and_then(|j| built.joint_nodes.get(j))
            && n < node_count
        {
            bones.insert(def.name.into(), json!({ "node": n }));
        }
    }
    let exts = obj.entry("extensions").or_insert_with(|| json!({}));
    let old = exts.get("VRMC_vrm").cloned();
    if let Some(e) = exts.as_object_mut() {
        e.remove("VRM");
        let mut vrm = json!({ "specVersion": "1.0", "meta": meta.to_json(), "humanoid": { "humanBones": bones } });
        for keep in ["expressions", "lookAt", "firstPerson"] {
            if let Some(v) = old.as_ref().and_then(|o| o.get(keep)) {
                vrm[keep] = v.clone();
            }
        }
        e.insert("VRMC_vrm".into(), vrm);
    }
    let used = obj.entry("extensionsUsed").or_insert_with(|| json!([]));
    if let Some(list) = used.as_array_mut() {
        list.retain(|v| v != "VRM");
        if !list.iter().any(|v| v == "VRMC_vrm") {
            list.push(json!("VRMC_vrm"));
        }
    }
    Ok(VrmAvatar { bytes: built.pack()?, metres_per_unit, warnings })
}

/// Puts every scene's nodes under one new root that turns the file's frame into VRM's (+Y up,
/// +Z forward, metres); nothing is added when the file is already so.
fn frame_root(root: &mut Value, turn: Quat, metres_per_unit: f32) -> Result<(), ExportError> {
    if turn.abs_diff_eq(Quat::IDENTITY, 1e-6) && (metres_per_unit - 1.0).abs() < 1e-6 {
        return Ok(());
    }
    let obj = root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
    let nodes =
        obj.get_mut("nodes").and_then(Value::as_array_mut).ok_or_else(|| ExportError::Document("no nodes".into()))?;
    let new = nodes.len();
    let scene = obj.get("scene").and_then(Value::as_u64).unwrap_or(0) as usize;
    let scenes =
        obj.get_mut("scenes").and_then(Value::as_array_mut).ok_or_else(|| ExportError::Document("no scenes".into()))?;
    let s = scenes.get_mut(scene).ok_or_else(|| ExportError::Document(format!("no scenes[{scene}]")))?;
    let children = s.get("nodes").cloned().unwrap_or_else(|| json!([]));
    s["nodes"] = json!([new]);
    let mut node = json!({ "name": "VRM frame", "rotation": turn.normalize().to_array(), "children": children });
    if (metres_per_unit - 1.0).abs() >= 1e-6 {
        node["scale"] = json!(Vec3::splat(metres_per_unit).to_array());
    }
    if let Some(nodes) = obj.get_mut("nodes").and_then(Value::as_array_mut) {
        nodes.push(node);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meta_takes_vrms_values_and_refuses_others() {
        let mut m = VrmMeta::default();
        m.set("title", "Hero").unwrap();
        m.set("author", "Ann; Bo").unwrap();
        m.set("commercialUsage", "corporation").unwrap();
        m.set("allowRedistribution", "yes").unwrap();
        m.set("license", "https://creativecommons.org/licenses/by/4.0/").unwrap();
        let j = m.to_json();
        assert_eq!(j["name"], "Hero");
        assert_eq!(j["authors"], json!(["Ann", "Bo"]));
        assert_eq!(j["commercialUsage"], "corporation");
        assert_eq!(j["allowRedistribution"], true);
        assert_eq!(j["licenseUrl"], "https://vrm.dev/licenses/1.0/");
        assert_eq!(j["otherLicenseUrl"], "https://creativecommons.org/licenses/by/4.0/");
        assert_eq!(j["modification"], "prohibited", "unset fields take the restrictive default");
        assert!(m.set("commercialUsage", "free").unwrap_err().contains("personalNonProfit"));
        assert!(m.set("author", " ; ").is_err());
        assert!(m.set("colour", "red").unwrap_err().contains("unknown meta key"));
    }

    #[test]
    fn the_demo_character_is_written_in_a_t_pose_bound_there() {
        let demo = crate::behavior::demo::character().unwrap();
        let map = JointMap::from_report(&crate::mapping::auto_map_imported(&demo));
        let avatar = export_vrm(&demo, &map, &VrmMeta::default()).unwrap();
        let back = crate::io::import(&avatar.bytes, Some(crate::Format::Glb), "demo", &|_| None).unwrap();
        assert_eq!(back.format, crate::Format::Vrm);
        assert_eq!(back.rest.source, crate::io::RestSource::NodeTransforms, "{:?}", back.warnings);
        assert_eq!(back.rest_pose().kind, crate::rest_pose::RestPoseKind::TPose);
        let table = back.humanoid.as_ref().unwrap();
        for (b, def) in HUMANOID.iter().enumerate() {
            let ours = map.get(b).map(|j| demo.skeleton.name(j));
            assert_eq!(table.joint(def.name), ours, "{}", def.name);
        }
        // A map without hands is refused, naming them.
        let mut handless = map.clone();
        handless.joints[bone("leftHand").unwrap()] = None;
        let e = export_vrm(&demo, &handless, &VrmMeta::default()).unwrap_err();
        assert!(e.to_string().contains("leftHand"), "{e}");
    }
}
