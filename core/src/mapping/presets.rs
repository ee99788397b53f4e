//! Joint maps in the engines' own preset formats, written and read back:
//!
//! - Unity's **HumanTemplate** (`.ht`): the YAML asset Unity's Avatar configuration loads through
//!   *Mapping > Load*, `m_BoneTemplate` from Unity's human bone names (`Hips`, `Left Thumb
//!   Proximal`, …) to the model's transform names.
//! - Godot 4's **BoneMap** (`.tres`): a text resource over `SkeletonProfileHumanoid`, one
//!   `bone_map/<ProfileBone> = &"joint"` per profile bone, as Godot's retarget import option
//!   takes it. Godot's importers turn `:` and `/` in bone names into `_`, so the joint names are
//!   written the way Godot shows them; reading resolves either spelling.
//!
//! Both name the bones differently from VRM 1.0; the tables here are the one place that knows
//! how. A read preset is a [`NamedMap`] (bone → joint name) until [`NamedMap::apply`] resolves it
//! on a skeleton, with the same errors a mapping file gives.

use super::{
    file::{JointMap, MapFileError},
    profile::{Bone, HUMANOID, bone},
};
use crate::skeleton::Skeleton;

/// A map by joint name, as a preset file holds it: (bone, joint name) in the file's order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NamedMap {
    /// Each mapped bone and the joint name the file gives it.
    pub bones: Vec<(Bone, String)>,
}

impl NamedMap {
    /// The map's names for `m`'s joints on `s`.
    #[must_use]
    pub fn from_map(s: &Skeleton, m: &JointMap) -> Self {
        Self { bones: (0..HUMANOID.len()).filter_map(|b| m.get(b).map(|j| (b, s.name(j).to_string()))).collect() }
    }

    /// Resolves the joint names on `s`: exactly, else as Godot spells them (`:` and `/` as `_`)
    /// when that names one joint. Errors list every name the skeleton lacks.
    pub fn apply(&self, s: &Skeleton) -> Result<JointMap, MapFileError> {
        let mut m = JointMap::default();
        let mut missing = Vec::new();
        for (b, name) in &self.bones {
            match find_joint(s, name) {
                Some(j) => m.joints[*b] = Some(j),
                None => missing.push(name.clone()),
            }
        }
        if missing.is_empty() { Ok(m) } else { Err(MapFileError::MissingJoints(missing)) }
    }
}

/// The joint called `name`, or the one joint whose Godot spelling is `name`.
fn find_joint(s: &Skeleton, name: &str) -> Option<usize> {
    if let Some(j) = s.find(name) {
        return Some(j);
    }
    let mut found = (0..s.len()).filter(|&j| godot_name(s.name(j)) == name);
    match (found.next(), found.next()) {
        (Some(j), None) => Some(j),
        _ => None,
    }
}

/// A joint name as Godot's scene importers spell it: `:` and `/` become `_`.
#[must_use]
pub fn godot_name(joint: &str) -> String {
    joint.replace([':', '/'], "_")
}

/// Unity's human bone name (`HumanTrait.BoneName`) for a VRM 1.0 bone. Unity counts a thumb's
/// segments from the metacarpal (its "Proximal" is VRM's metacarpal); the other names are the
/// VRM names capitalised, fingers as `Left Index Proximal`.
#[must_use]
pub fn unity_name(b: Bone) -> String {
    let vrm = HUMANOID[b].name;
    for (side, unity_side) in [("left", "Left"), ("right", "Right")] {
        for finger in ["Thumb", "Index", "Middle", "Ring", "Little"] {
            if let Some(segment) = vrm.strip_prefix(side).and_then(|r| r.strip_prefix(finger)) {
                let segment = match (finger, segment) {
                    ("Thumb", "Metacarpal") => "Proximal",
                    ("Thumb", "Proximal") => "Intermediate",
                    (_, s) => s,
                };
                return format!("{unity_side} {finger} {segment}");
            }
        }
    }
    capitalised(vrm)
}

/// Godot's `SkeletonProfileHumanoid` bone name for a VRM 1.0 bone: the VRM name capitalised.
#[must_use]
pub fn godot_profile_name(b: Bone) -> String {
    capitalised(HUMANOID[b].name)
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}

/// The bone a Unity human bone name stands for.
fn from_unity_name(name: &str) -> Option<Bone> {
    (0..HUMANOID.len()).find(|&b| unity_name(b) == name)
}

/// The bone a Godot profile bone name stands for (`Root` stands for none).
fn from_godot_name(name: &str) -> Option<Bone> {
    (0..HUMANOID.len()).find(|&b| godot_profile_name(b) == name)
}

/// A Unity HumanTemplate (`.ht`) named `name` for `m` on `s`.
#[must_use]
pub fn unity_ht(s: &Skeleton, m: &JointMap, name: &str) -> String {
    let mut out = String::from(
        "%YAML 1.1\n%TAG !u! tag:unity3d.com,2011:\n--- !u!1105 &110500000\nHumanTemplate:\n  m_ObjectHideFlags: 0\n  m_CorrespondingSourceObject: {fileID: 0}\n  m_PrefabInstance: {fileID: 0}\n  m_PrefabAsset: {fileID: 0}\n",
    );
    out.push_str(&format!("  m_Name: {}\n", yaml_scalar(name)));
    let bones = NamedMap::from_map(s, m).bones;
    if bones.is_empty() {
        out.push_str("  m_BoneTemplate: {}\n");
        return out;
    }
    out.push_str("  m_BoneTemplate:\n");
    for (b, joint) in bones {
        out.push_str(&format!("    {}: {}\n", unity_name(b), yaml_scalar(&joint)));
    }
    out
}

/// A YAML scalar: plain when it is a safe word, else double-quoted with escapes.
fn yaml_scalar(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        && s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && !matches!(s.to_ascii_lowercase().as_str(), "null" | "true" | "false" | "yes" | "no" | "on" | "off");
    if plain { s.to_string() } else { quote(s) }
}

/// A double-quoted string as YAML and Godot both read it: `"` and `\` escaped, `\n` and `\t`,
/// other control characters as `\uXXXX`.
fn quote(s: &str) -> String {
    let mut q = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            '\n' => q.push_str("\\n"),
            '\t' => q.push_str("\\t"),
            c if (c as u32) < 0x20 => q.push_str(&format!("\\u{:04x}", c as u32)),
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

/// The body of a double-quoted string (after its opening `"`), unescaped as YAML and Godot
/// write it, and the text after its closing quote.
fn unquote(body: &str) -> Option<(String, &str)> {
    let mut out = String::new();
    let mut chars = body.char_indices();
    while let Some((i, c)) = chars.next() {
        match c {
            '"' => return Some((out, &body[i + 1..])),
            '\\' => match chars.next()?.1 {
                'n' => out.push('\n'),
                't' => out.push('\t'),
                e @ ('x' | 'u') => {
                    let digits = if e == 'x' { 2 } else { 4 };
                    let h: String = (0..digits).filter_map(|_| chars.next().map(|c| c.1)).collect();
                    out.push(char::from_u32(u32::from_str_radix(&h, 16).ok()?)?);
                }
                c => out.push(c),
            },
            c => out.push(c),
        }
    }
    None
}

/// Reads a Unity HumanTemplate's `m_BoneTemplate`.
///
/// # Errors
/// [`MapFileError::Malformed`] (with the line) when the text is not a HumanTemplate or a line
/// cannot be read; [`MapFileError::UnknownBones`] for keys that are not Unity human bones.
pub fn read_unity_ht(text: &str) -> Result<NamedMap, MapFileError> {
    let lines: Vec<&str> = text.lines().collect();
    if !lines.iter().any(|l| l.trim_end() == "HumanTemplate:") {
        return Err(MapFileError::Malformed("no HumanTemplate object (is this a Unity .ht file?)".into()));
    }
    let Some(start) = lines.iter().position(|l| l.trim_start().starts_with("m_BoneTemplate:")) else {
        return Err(MapFileError::Malformed("the HumanTemplate has no m_BoneTemplate".into()));
    };
    let head = lines[start];
    let indent = head.len() - head.trim_start().len();
    let rest = head.trim_start()["m_BoneTemplate:".len()..].trim();
    if rest == "{}" {
        return Ok(NamedMap::default());
    }
    let mut map = NamedMap::default();
    let mut unknown = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(start + 1) {
        let body = line.trim_start();
        if body.is_empty() || body.starts_with('#') {
            continue;
        }
        if line.len() - body.len() <= indent {
            break;
        }
        let at = |why: &str| MapFileError::Malformed(format!("line {}: {why}", i + 1));
        let (key, rest) = yaml_token(body).ok_or_else(|| at("expected `Bone: joint`"))?;
        let rest = rest.trim_start().strip_prefix(':').ok_or_else(|| at("expected `:` after the bone name"))?;
        let (joint, tail) = yaml_token(rest.trim_start()).ok_or_else(|| at("expected a joint name"))?;
        if !(tail.trim().is_empty() || tail.trim_start().starts_with('#')) {
            return Err(at("unexpected text after the joint name"));
        }
        match from_unity_name(&key) {
            Some(b) if !joint.is_empty() => map.bones.push((b, joint)),
            Some(_) => {}
            None => unknown.push(key),
        }
    }
    if unknown.is_empty() { Ok(map) } else { Err(MapFileError::UnknownBones(unknown)) }
}

/// One YAML scalar at the start of `s` (plain up to `: `/`:` at the end or ` #`, or quoted),
/// and the rest of the text.
fn yaml_token(s: &str) -> Option<(String, &str)> {
    if let Some(body) = s.strip_prefix('"') {
        return unquote(body);
    }
    if let Some(body) = s.strip_prefix('\'') {
        let mut out = String::new();
        let mut rest = body;
        loop {
            let q = rest.find('\'')?;
            out.push_str(&rest[..q]);
            rest = &rest[q + 1..];
            match rest.strip_prefix('\'') {
                Some(r) => {
                    out.push('\'');
                    rest = r;
                }
                None => return Some((out, rest)),
            }
        }
    }
    let bytes = s.as_bytes();
    let mut end = s.len();
    for i in 0..bytes.len() {
        let next_blank = bytes.get(i + 1).is_none_or(|c| *c == b' ' || *c == b'\t');
        if (bytes[i] == b':' && next_blank) || (bytes[i] == b'#' && i > 0 && bytes[i - 1] == b' ') {
            end = i;
            break;
        }
    }
    Some((s[..end].trim_end().to_string(), &s[end..]))
}

/// A Godot 4 BoneMap resource (`.tres`) for `m` on `s`: every profile bone, the unmapped ones
/// (and `Root`) empty, joint names as Godot's importers spell them.
#[must_use]
pub fn godot_tres(s: &Skeleton, m: &JointMap) -> String {
    let mut out = String::from(
        "[gd_resource type=\"BoneMap\" load_steps=2 format=3]\n\n[sub_resource type=\"SkeletonProfileHumanoid\" id=\"SkeletonProfileHumanoid_1\"]\n\n[resource]\nprofile = SubResource(\"SkeletonProfileHumanoid_1\")\nbone_map/Root = &\"\"\n",
    );
    for b in 0..HUMANOID.len() {
        let joint = m.get(b).map(|j| godot_name(s.name(j))).unwrap_or_default();
        out.push_str(&format!("bone_map/{} = &{}\n", godot_profile_name(b), quote(&joint)));
    }
    out
}

/// Reads a Godot BoneMap resource's `bone_map/…` properties.
///
/// # Errors
/// [`MapFileError::Malformed`] (with the line) when the text is not a BoneMap resource or a
/// property cannot be read; [`MapFileError::UnknownBones`] for profile bones we do not know.
pub fn read_godot_tres(text: &str) -> Result<NamedMap, MapFileError> {
    let mut lines = text.lines().enumerate();
    let is_bone_map = lines
        .by_ref()
        .map(|(_, l)| l.trim())
        .find(|l| !l.is_empty() && !l.starts_with(';'))
        .is_some_and(|h| h.starts_with("[gd_resource") && h.contains("type=\"BoneMap\""));
    if !is_bone_map {
        return Err(MapFileError::Malformed(
            "not a Godot BoneMap resource (expected [gd_resource type=\"BoneMap\" …])".into(),
        ));
    }
    let mut map = NamedMap::default();
    let mut unknown = Vec::new();
    let mut in_resource = false;
    for (i, line) in lines {
        let line = line.trim();
        if line.starts_with('[') {
            in_resource = line == "[resource]";
            continue;
        }
        let Some(prop) = line.strip_prefix("bone_map/").filter(|_| in_resource) else { continue };
        let at = |why: &str| MapFileError::Malformed(format!("line {}: {why}", i + 1));
        let (name, value) = prop.split_once('=').ok_or_else(|| at("expected `bone_map/Bone = &\"joint\"`"))?;
        let value = value.trim();
        let value = value.strip_prefix('&').unwrap_or(value);
        let (joint, tail) =
            value.strip_prefix('"').and_then(unquote).ok_or_else(|| at("expected a quoted joint name"))?;
        if !tail.trim().is_empty() {
            return Err(at("unexpected text after the joint name"));
        }
        let name = name.trim();
        if name == "Root" {
            continue;
        }
        match from_godot_name(name) {
            Some(b) if !joint.is_empty() => map.bones.push((b, joint)),
            Some(_) => {}
            None => unknown.push(name.to_string()),
        }
    }
    if unknown.is_empty() { Ok(map) } else { Err(MapFileError::UnknownBones(unknown)) }
}

/// The bone names of a file's own humanoid table (VRM 1.0 names) as a [`NamedMap`].
///
/// # Errors
/// [`MapFileError::UnknownBones`] for names that are not VRM 1.0 bones.
pub fn from_table(table: &crate::io::HumanoidTable) -> Result<NamedMap, MapFileError> {
    let mut map = NamedMap::default();
    let mut unknown = Vec::new();
    for (name, joint) in &table.bones {
        match bone(name) {
            Some(b) => map.bones.push((b, joint.clone())),
            None => unknown.push(name.clone()),
        }
    }
    if unknown.is_empty() { Ok(map) } else { Err(MapFileError::UnknownBones(unknown)) }
}

/// A format a joint map is saved in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresetFormat {
    /// Our own mapping file (`.map.json`): the map, the bones set by hand and the skeleton's id.
    MapJson,
    /// Unity's HumanTemplate (`.ht`).
    UnityHt,
    /// Godot 4's BoneMap resource (`.tres`).
    GodotTres,
}

impl PresetFormat {
    /// The format a file name says (`.ht`, `.tres`, anything else our JSON).
    #[must_use]
    pub fn from_file_name(name: &str) -> Self {
        let lower = name.to_ascii_lowercase();
        if lower.ends_with(".ht") {
            Self::UnityHt
        } else if lower.ends_with(".tres") {
            Self::GodotTres
        } else {
            Self::MapJson
        }
    }

    /// The file name's usual ending.
    #[must_use]
    pub fn extension(self) -> &'static str {
        match self {
            Self::MapJson => "map.json",
            Self::UnityHt => "ht",
            Self::GodotTres => "tres",
        }
    }

    /// Short name, as the CLI takes it.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::MapJson => "json",
            Self::UnityHt => "unity",
            Self::GodotTres => "godot",
        }
    }

    /// The text of `m` on `s` in this format; `name` names the asset where the format has one.
    #[must_use]
    pub fn write(self, s: &Skeleton, m: &JointMap, name: &str) -> String {
        match self {
            Self::MapJson => super::MapFile::new(s, m).to_json(),
            Self::UnityHt => unity_ht(s, m, name),
            Self::GodotTres => godot_tres(s, m),
        }
    }

    /// Reads a map in this format and resolves it on `s`.
    ///
    /// # Errors
    /// The text cannot be read in this format, or names joints `s` lacks.
    pub fn read(self, text: &str, s: &Skeleton) -> Result<JointMap, MapFileError> {
        match self {
            Self::MapJson => super::MapFile::from_json(text)?.apply(s),
            Self::UnityHt => read_unity_ht(text)?.apply(s),
            Self::GodotTres => read_godot_tres(text)?.apply(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unity_names_follow_unitys_thumb_counting() {
        let b = |n| bone(n).unwrap();
        assert_eq!(unity_name(b("hips")), "Hips");
        assert_eq!(unity_name(b("upperChest")), "UpperChest");
        assert_eq!(unity_name(b("leftThumbMetacarpal")), "Left Thumb Proximal");
        assert_eq!(unity_name(b("rightThumbProximal")), "Right Thumb Intermediate");
        assert_eq!(unity_name(b("rightThumbDistal")), "Right Thumb Distal");
        assert_eq!(unity_name(b("leftLittleIntermediate")), "Left Little Intermediate");
        assert_eq!(godot_profile_name(b("leftThumbMetacarpal")), "LeftThumbMetacarpal");
        let all: std::collections::HashSet<String> = (0..HUMANOID.len()).map(unity_name).collect();
        assert_eq!(all.len(), HUMANOID.len(), "one Unity name per bone");
    }

    #[test]
    fn yaml_tokens_read_plain_and_quoted_scalars() {
        assert_eq!(yaml_token("Hips: mixamorig:Hips").unwrap().0, "Hips");
        assert_eq!(yaml_token("mixamorig:Hips # c").unwrap().0, "mixamorig:Hips");
        assert_eq!(yaml_token("\"a \\\"b\\\" c\": x").unwrap(), ("a \"b\" c".to_string(), ": x"));
        assert_eq!(yaml_token("'it''s'").unwrap().0, "it's");
        assert_eq!(yaml_scalar("Hips"), "Hips");
        assert_eq!(yaml_scalar("mixamorig:Hips"), "\"mixamorig:Hips\"");
        assert_eq!(yaml_scalar("yes"), "\"yes\"");
    }

    #[test]
    fn malformed_presets_name_the_line() {
        let e = read_unity_ht("HumanTemplate:\n  m_BoneTemplate:\n    Hips mixamo\n").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = read_unity_ht("HumanTemplate:\n  m_BoneTemplate:\n    Tail: t\n").unwrap_err();
        assert!(e.to_string().contains("Tail"), "{e}");
        let e = read_godot_tres("[gd_resource type=\"BoneMap\" format=3]\n[resource]\nbone_map/Hips = &hips\n")
            .unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        assert!(read_godot_tres("[gd_resource type=\"Animation\" format=3]\n").is_err());
    }

    #[test]
    fn presets_read_back_to_the_map_they_were_written_from() {
        use crate::{
            math::Transform,
            skeleton::{RawJoint, RawSkeleton},
        };
        let names = ["mixamorig:Hips", "mixamorig:Spine", "head \"top\"", "a/b", "thumb"];
        let joints = names
            .iter()
            .enumerate()
            .map(|(i, n)| RawJoint::new(*n, i.checked_sub(1), Transform::from_translation(glam::Vec3::Y)))
            .collect();
        let s = Skeleton::from_raw(&RawSkeleton { joints }).unwrap().0;
        let mut m = JointMap::default();
        for (b, j) in [("hips", 0), ("spine", 1), ("head", 2), ("neck", 3), ("leftThumbMetacarpal", 4)] {
            m.joints[bone(b).unwrap()] = Some(j);
        }
        for f in [PresetFormat::UnityHt, PresetFormat::GodotTres, PresetFormat::MapJson] {
            let text = f.write(&s, &m, "Test");
            assert_eq!(f.read(&text, &s).unwrap().joints, m.joints, "{f:?}:\n{text}");
        }
        assert!(godot_tres(&s, &m).contains("bone_map/Hips = &\"mixamorig_Hips\""));
        assert!(unity_ht(&s, &m, "Test").contains("    Left Thumb Proximal: thumb\n"));
    }
}
