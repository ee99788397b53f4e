//! What a character's file offers a face: its morph targets with their names and the VRM
//! expressions that bind them (VRM 1.0 `VRMC_vrm.expressions`, VRM 0.x `blendShapeMaster`),
//! and the jaw joint of its joint map.

use serde_json::Value;

use crate::{JointIndex, mapping::JointMap};

/// One morph target of one glTF mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct MorphTarget {
    /// The glTF mesh index.
    pub mesh: usize,
    /// The mesh's name (`meshes[i]` where it has none).
    pub mesh_name: String,
    /// The target's index within the mesh's primitives.
    pub index: usize,
    /// Its name (`extras.targetNames` of the mesh or of its first primitive), where the file names it.
    pub name: Option<String>,
}

/// A weight on one morph target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MorphBind {
    /// The glTF mesh index.
    pub mesh: usize,
    /// The target's index within the mesh.
    pub target: usize,
    /// Its weight, 0..1.
    pub weight: f32,
}

/// A VRM expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expression {
    /// Its name in the file.
    pub name: String,
    /// The VRM 1.0 preset it is (a VRM 0.x preset converted: `a` is `aa`, `joy` is `happy`,
    /// `fun` is `relaxed`, `sorrow` is `sad`), `None` for a custom expression.
    pub preset: Option<String>,
    /// `VRM 1.0` or `VRM 0.x`.
    pub source: &'static str,
    /// The morph targets it sets.
    pub binds: Vec<MorphBind>,
    /// Whether it also changes materials or texture transforms (what a VRM player shows, a plain
    /// glTF reader does not).
    pub material_binds: bool,
}

/// Everything a face map is made from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaceSources {
    /// Every morph target of every mesh.
    pub targets: Vec<MorphTarget>,
    /// The file's VRM expressions.
    pub expressions: Vec<Expression>,
    /// The jaw joint (from the joint map).
    pub jaw: Option<JointIndex>,
    /// The jaw joint's name.
    pub jaw_name: Option<String>,
}

impl FaceSources {
    /// Reads the morph targets and VRM expressions of a glTF/VRM document's JSON (malformed
    /// entries count as absent).
    #[must_use]
    pub fn from_gltf_json(json: &Value) -> Self {
        let targets = morph_targets(json);
        let mut expressions = vrm1_expressions(json);
        expressions.extend(vrm0_expressions(json));
        // A bind to a target that does not exist binds nothing.
        for e in &mut expressions {
            e.binds.retain(|b| targets.iter().any(|t| t.mesh == b.mesh && t.index == b.target));
        }
        Self { targets, expressions, jaw: None, jaw_name: None }
    }

    /// What an imported character offers: its document's morph targets and expressions, and the
    /// jaw joint of `map`.
    #[must_use]
    pub fn from_imported(imported: &crate::Imported, map: &JointMap) -> Self {
        let mut s = match &imported.gltf {
            Some(g) => Self::from_gltf_json(&g.json),
            // Without a document (FBX), the meshes name their own targets.
            None => Self { targets: mesh_targets(imported), ..Self::default() },
        };
        s.jaw = crate::mapping::bone("jaw").and_then(|b| map.get(b));
        s.jaw_name = s.jaw.map(|j| imported.skeleton.name(j).to_string());
        s
    }

    /// The named morph targets grouped by name: one entry per distinct name, binding every mesh's
    /// target of that name at weight 1 (a head, its teeth and eyes often each carry `mouthOpen`).
    #[must_use]
    pub fn named_targets(&self) -> Vec<(String, Vec<MorphBind>)> {
        let mut out: Vec<(String, Vec<MorphBind>)> = Vec::new();
        for t in &self.targets {
            let Some(name) = &t.name else { continue };
            let bind = MorphBind { mesh: t.mesh, target: t.index, weight: 1.0 };
            match out.iter_mut().find(|(n, _)| n == name) {
                Some((_, binds)) => binds.push(bind),
                None => out.push((name.clone(), vec![bind])),
            }
        }
        out
    }

    /// Whether the file has anything a face map can use.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty() && self.expressions.is_empty() && self.jaw.is_none()
    }
}

/// The morph targets the imported meshes name themselves (FBX blend shapes), keyed by
/// [`crate::Imported::morph_key`].
fn mesh_targets(imported: &crate::Imported) -> Vec<MorphTarget> {
    let mut out = Vec::new();
    for (i, m) in imported.meshes.iter().enumerate() {
        let Some(key) = imported.morph_key(i) else { continue };
        let count = m.primitives.iter().map(|p| p.morph_positions.len()).max().unwrap_or(0);
        out.extend((0..count).map(|t| MorphTarget {
            mesh: key,
            mesh_name: m.name.clone(),
            index: t,
            name: m.morph_names.get(t).cloned(),
        }));
    }
    out
}

fn list<'a>(v: &'a Value, key: &str) -> &'a [Value] {
    v.get(key).and_then(Value::as_array).map_or(&[], Vec::as_slice)
}

fn names(v: Option<&Value>) -> Vec<Option<String>> {
    v.and_then(Value::as_array).map_or_else(Vec::new, |a| a.iter().map(|n| n.as_str().map(str::to_string)).collect())
}

/// Every mesh's morph targets, named by the mesh's `extras.targetNames`, else its first
/// primitive's that has them (as Blender's exporter writes some files).
fn morph_targets(json: &Value) -> Vec<MorphTarget> {
    let mut out = Vec::new();
    for (mesh, m) in list(json, "meshes").iter().enumerate() {
        let prims = list(m, "primitives");
        let count = prims.iter().map(|p| list(p, "targets").len()).max().unwrap_or(0);
        if count == 0 {
            continue;
        }
        let mut n = names(m.pointer("/extras/targetNames"));
        if n.is_empty() {
            n = prims
                .iter()
                .map(|p| names(p.pointer("/extras/targetNames")))
                .find(|n| !n.is_empty())
                .unwrap_or_default();
        }
        let mesh_name = m.get("name").and_then(Value::as_str).map_or_else(|| format!("meshes[{mesh}]"), str::to_string);
        for index in 0..count {
            let name = n.get(index).cloned().flatten().filter(|s| !s.is_empty());
            out.push(MorphTarget { mesh, mesh_name: mesh_name.clone(), index, name });
        }
    }
    out
}

/// VRM 1.0: `extensions.VRMC_vrm.expressions.{preset,custom}`, binds by node.
fn vrm1_expressions(json: &Value) -> Vec<Expression> {
    let Some(ex) = json.pointer("/extensions/VRMC_vrm/expressions") else { return Vec::new() };
    let nodes = list(json, "nodes");
    let mut out = Vec::new();
    for (group, preset) in [("preset", true), ("custom", false)] {
        let Some(map) = ex.get(group).and_then(Value::as_object) else { continue };
        for (name, e) in map {
            let binds = list(e, "morphTargetBinds")
                .iter()
                .filter_map(|b| {
                    let node = usize::try_from(b.get("node")?.as_u64()?).ok()?;
                    let mesh = usize::try_from(nodes.get(node)?.get("mesh")?.as_u64()?).ok()?;
                    let target = usize::try_from(b.get("index")?.as_u64()?).ok()?;
                    let weight = b.get("weight").and_then(Value::as_f64).unwrap_or(1.0) as f32;
                    Some(MorphBind { mesh, target, weight: weight.clamp(0.0, 1.0) })
                })
                .collect();
            let material_binds = ["materialColorBinds", "textureTransformBinds"].iter().any(|k| !list(e, k).is_empty());
            out.push(Expression {
                name: name.clone(),
                preset: preset.then(|| name.clone()),
                source: "VRM 1.0",
                binds,
                material_binds,
            });
        }
    }
    out
}

/// The VRM 1.0 preset of a VRM 0.x `presetName`.
fn vrm0_preset(p: &str) -> Option<&'static str> {
    Some(match p.to_ascii_lowercase().as_str() {
        "neutral" => "neutral",
        "a" => "aa",
        "i" => "ih",
        "u" => "ou",
        "e" => "ee",
        "o" => "oh",
        "blink" => "blink",
        "blink_l" => "blinkLeft",
        "blink_r" => "blinkRight",
        "joy" => "happy",
        "angry" => "angry",
        "sorrow" => "sad",
        "fun" => "relaxed",
        "surprised" => "surprised",
        "lookup" => "lookUp",
        "lookdown" => "lookDown",
        "lookleft" => "lookLeft",
        "lookright" => "lookRight",
        _ => return None,
    })
}

/// VRM 0.x: `extensions.VRM.blendShapeMaster.blendShapeGroups`, binds by mesh, weights 0..100.
fn vrm0_expressions(json: &Value) -> Vec<Expression> {
    let Some(groups) = json.pointer("/extensions/VRM/blendShapeMaster/blendShapeGroups").and_then(Value::as_array)
    else {
        return Vec::new();
    };
    groups
        .iter()
        .filter_map(|g| {
            let name = g.get("name").and_then(Value::as_str)?.to_string();
            let preset = g.get("presetName").and_then(Value::as_str).and_then(vrm0_preset).map(str::to_string);
            let binds = list(g, "binds")
                .iter()
                .filter_map(|b| {
                    let mesh = usize::try_from(b.get("mesh")?.as_u64()?).ok()?;
                    let target = usize::try_from(b.get("index")?.as_u64()?).ok()?;
                    let weight = b.get("weight").and_then(Value::as_f64).unwrap_or(100.0) as f32 / 100.0;
                    Some(MorphBind { mesh, target, weight: weight.clamp(0.0, 1.0) })
                })
                .collect();
            let material_binds = !list(g, "materialValues").is_empty();
            Some(Expression { name, preset, source: "VRM 0.x", binds, material_binds })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_expressions_and_binds_are_read() {
        let doc = serde_json::json!({
            "nodes": [{"mesh": 1}],
            "meshes": [
                {"name": "Body", "primitives": [{"targets": [{}, {}]}], "extras": {"targetNames": ["jawOpen", "blink"]}},
                {"primitives": [{"targets": [{}], "extras": {"targetNames": ["ah"]}}]}
            ],
            "extensions": {
                "VRMC_vrm": {"expressions": {
                    "preset": {"aa": {"morphTargetBinds": [{"node": 0, "index": 0, "weight": 1.0}]}},
                    "custom": {"smirk": {"morphTargetBinds": [{"node": 0, "index": 7}]}}
                }},
                "VRM": {"blendShapeMaster": {"blendShapeGroups": [
                    {"name": "Joy", "presetName": "joy", "binds": [{"mesh": 0, "index": 1, "weight": 50}]}
                ]}}
            }
        });
        let s = FaceSources::from_gltf_json(&doc);
        assert_eq!(s.targets.len(), 3);
        assert_eq!(s.targets[2].name.as_deref(), Some("ah"));
        assert_eq!(s.targets[2].mesh_name, "meshes[1]");
        let aa = s.expressions.iter().find(|e| e.name == "aa").unwrap();
        assert_eq!(aa.binds, vec![MorphBind { mesh: 1, target: 0, weight: 1.0 }]);
        let smirk = s.expressions.iter().find(|e| e.name == "smirk").unwrap();
        assert_eq!(smirk.preset, None);
        assert!(smirk.binds.is_empty(), "a bind to a missing target is dropped");
        let joy = s.expressions.iter().find(|e| e.name == "Joy").unwrap();
        assert_eq!((joy.preset.as_deref(), joy.source), (Some("happy"), "VRM 0.x"));
        assert_eq!(joy.binds[0].weight, 0.5);
        assert_eq!(s.named_targets().len(), 3);
    }
}
