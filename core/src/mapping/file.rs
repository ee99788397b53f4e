//! Joint maps and the mapping file (`.map.json`).
//!
//! ```json
//! {"version": 1, "skeleton": {"joints": 65, "hash": "9f1c..."},
//!  "map": {"hips": "mixamorig:Hips", ...}, "locked": ["leftHand"],
//!  "face": {"aa": "mouthOpen", "blink": ""}}
//! ```
//! `face` (optional) holds the face-map entries the artist set by hand: canonical face shape ->
//! the morph target name that makes it (`""`: the character has no such shape).
//! `hash` is FNV-1a (64 bit, hex) over the joint names and parent indices, so a map is known to
//! belong to a skeleton; loading onto a skeleton that lacks some mapped joints is an error that
//! lists them.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{
    auto::MappingReport,
    profile::{Bone, HUMANOID, bone},
};
use crate::skeleton::{JointIndex, Skeleton};

/// Canonical bone -> joint, plus which bones the user set by hand.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JointMap {
    /// One entry per bone of [`HUMANOID`].
    pub joints: Vec<Option<JointIndex>>,
    /// Bones set by hand (kept when the automatic map is run again).
    pub locked: Vec<bool>,
    /// Face shapes set by hand: canonical shape -> morph target name (`""`: none), over the
    /// automatic face map (see [`crate::face::face_map_of`]).
    pub face: BTreeMap<String, String>,
}

impl Default for JointMap {
    fn default() -> Self {
        Self { joints: vec![None; HUMANOID.len()], locked: vec![false; HUMANOID.len()], face: BTreeMap::new() }
    }
}

impl JointMap {
    /// The bones a humanoid must have (VRM 1.0's required bones) that this map leaves out.
    #[must_use]
    pub fn missing_required(&self) -> Vec<Bone> {
        (0..HUMANOID.len()).filter(|&b| HUMANOID[b].required && self.get(b).is_none()).collect()
    }

    /// The automatic guess, nothing locked.
    #[must_use]
    pub fn from_report(r: &MappingReport) -> Self {
        let mut m = Self::default();
        for g in &r.bones {
            if let Some(slot) = m.joints.get_mut(g.bone) {
                *slot = g.joint;
            }
        }
        m
    }

    /// Joint of a bone.
    #[must_use]
    pub fn get(&self, b: Bone) -> Option<JointIndex> {
        self.joints.get(b).copied().flatten()
    }
}

/// Why a mapping file could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapFileError {
    /// Not JSON or not the expected shape.
    #[error("not a mapping file: {0}")]
    Malformed(String),
    /// A newer or unknown format version.
    #[error("mapping file version {0} is not supported (expected 1)")]
    Version(u32),
    /// Bone names that are not canonical.
    #[error("unknown canonical bones: {}", .0.join(", "))]
    UnknownBones(Vec<String>),
    /// Joints the map names that the skeleton does not have.
    #[error("the skeleton has none of these mapped joints: {}", .0.join(", "))]
    MissingJoints(Vec<String>),
}

/// Identity of the skeleton a map was made for.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SkeletonId {
    /// Joint count.
    pub joints: usize,
    /// FNV-1a hash of names and parents, hex.
    pub hash: String,
}

/// The on-disk mapping file.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapFile {
    /// Format version (1).
    pub version: u32,
    /// The skeleton it belongs to.
    pub skeleton: SkeletonId,
    /// VRM bone name -> joint name, in profile order when written.
    pub map: BTreeMap<String, String>,
    /// Bones set by hand.
    #[serde(default)]
    pub locked: Vec<String>,
    /// Face shapes set by hand: canonical shape -> morph target name (`""`: none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub face: BTreeMap<String, String>,
}

/// FNV-1a over joint names and parent indices.
#[must_use]
pub fn skeleton_id(s: &Skeleton) -> SkeletonId {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for j in 0..s.len() {
        eat(s.name(j).as_bytes());
        eat(&[0]);
        eat(&s.parent(j).map_or(u32::MAX, |p| p as u32).to_le_bytes());
    }
    SkeletonId { joints: s.len(), hash: format!("{h:016x}") }
}

impl MapFile {
    /// Builds the file for a skeleton and map.
    #[must_use]
    pub fn new(s: &Skeleton, m: &JointMap) -> Self {
        let mut map = BTreeMap::new();
        let mut locked = Vec::new();
        for (b, def) in HUMANOID.iter().enumerate() {
            if let Some(j) = m.get(b) {
                map.insert(def.name.to_string(), s.name(j).to_string());
            }
            if m.locked.get(b).copied().unwrap_or(false) {
                locked.push(def.name.to_string());
            }
        }
        Self { version: 1, skeleton: skeleton_id(s), map, locked, face: m.face.clone() }
    }

    /// Pretty JSON text.
    #[must_use]
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Parses the JSON text.
    pub fn from_json(text: &str) -> Result<Self, MapFileError> {
        let f: Self = serde_json::from_str(text).map_err(|e| MapFileError::Malformed(e.to_string()))?;
        if f.version != 1 {
            return Err(MapFileError::Version(f.version));
        }
        Ok(f)
    }

    /// Resolves joint names on a skeleton. Errors list every unknown bone or missing joint.
    pub fn apply(&self, s: &Skeleton) -> Result<JointMap, MapFileError> {
        let unknown: Vec<String> = self.map.keys().chain(&self.locked).filter(|b| bone(b).is_none()).cloned().collect();
        if !unknown.is_empty() {
            return Err(MapFileError::UnknownBones(unknown));
        }
        let missing: Vec<String> = self.map.values().filter(|j| s.find(j).is_none()).cloned().collect();
        if !missing.is_empty() {
            return Err(MapFileError::MissingJoints(missing));
        }
        let mut m = JointMap::default();
        for (b, j) in &self.map {
            if let (Some(b), Some(j)) = (bone(b), s.find(j)) {
                m.joints[b] = Some(j);
            }
        }
        for b in &self.locked {
            if let Some(b) = bone(b) {
                m.locked[b] = true;
            }
        }
        // Face entries for shapes that are not canonical are dropped.
        m.face = self
            .face
            .iter()
            .filter(|(k, _)| crate::face::face_shape(k).is_some())
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        Ok(m)
    }

    /// True when the file was made for exactly this skeleton (same names and parents).
    #[must_use]
    pub fn matches(&self, s: &Skeleton) -> bool {
        self.skeleton == skeleton_id(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        math::Transform,
        skeleton::{RawJoint, RawSkeleton},
    };
    use glam::Vec3;

    fn skel(names: &[&str]) -> Skeleton {
        let joints = names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                RawJoint::new(*n, if i == 0 { None } else { Some(i - 1) }, Transform::from_translation(Vec3::Y))
            })
            .collect();
        Skeleton::from_raw(&RawSkeleton { joints }).unwrap().0
    }

    #[test]
    fn round_trip_and_errors() {
        let s = skel(&["Hips", "Spine", "Head"]);
        let mut m = JointMap::default();
        m.joints[bone("hips").unwrap()] = Some(0);
        m.joints[bone("head").unwrap()] = Some(2);
        m.locked[bone("head").unwrap()] = true;
        let f = MapFile::new(&s, &m);
        let text = f.to_json();
        assert!(text.contains("\"hips\": \"Hips\""), "{text}");
        let back = MapFile::from_json(&text).unwrap();
        assert!(back.matches(&s));
        assert_eq!(back.apply(&s).unwrap(), m);
        let other = skel(&["pelvis", "Spine", "skull"]);
        assert!(!back.matches(&other));
        match back.apply(&other).unwrap_err() {
            MapFileError::MissingJoints(v) => assert_eq!(v, vec!["Head".to_string(), "Hips".to_string()]),
            e => panic!("{e}"),
        }
        assert!(matches!(MapFile::from_json("{}").unwrap_err(), MapFileError::Malformed(_)));
        let v2 = text.replace("\"version\": 1", "\"version\": 2");
        assert_eq!(MapFile::from_json(&v2).unwrap_err(), MapFileError::Version(2));
    }

    #[test]
    fn hand_set_face_entries_are_saved_and_read_back() {
        let s = skel(&["Hips", "Spine"]);
        let mut m = JointMap::default();
        m.face.insert("aa".into(), "mouthOpen".into());
        m.face.insert("blink".into(), String::new());
        let text = MapFile::new(&s, &m).to_json();
        assert!(text.contains("\"face\""), "{text}");
        let back = MapFile::from_json(&text).unwrap().apply(&s).unwrap();
        assert_eq!(back.face, m.face);
        // A file without a face section (and one naming a shape that is not canonical) reads too.
        let plain = MapFile::new(&s, &JointMap::default()).to_json();
        assert!(!plain.contains("face"), "{plain}");
        let odd = text.replace("\"blink\"", "\"wiggle\"");
        let back = MapFile::from_json(&odd).unwrap().apply(&s).unwrap();
        assert_eq!(back.face.len(), 1);
    }
}
