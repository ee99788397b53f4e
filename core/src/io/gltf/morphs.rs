//! What a glTF document animates besides its joints, for `inspect`: the morph targets (blend
//! shapes) of each mesh, named as the mesh's `extras.targetNames` names them, and the animations
//! that drive only morph weights (a morph-animated bird or a face take), which a skeleton
//! transfer does not carry.

use serde_json::Value;

/// The morph targets of one mesh.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MorphSet {
    /// The mesh's name (`meshes[i]` when it has none).
    pub mesh: String,
    /// Targets per primitive (the most any primitive has).
    pub targets: usize,
    /// The targets' names, where the file names them.
    pub names: Vec<String>,
}

/// The morph targets and morph-only animations of a document.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Morphs {
    /// Meshes with morph targets.
    pub sets: Vec<MorphSet>,
    /// Names of the animations whose every channel drives morph weights.
    pub animations: Vec<String>,
}

/// Reads the morph targets and morph-only animations from a document's JSON (a malformed entry
/// counts as none).
#[must_use]
pub fn morphs(json: &Value) -> Morphs {
    let list = |v: &Value, key: &str| v.get(key).and_then(Value::as_array).cloned().unwrap_or_default();
    let mut out = Morphs::default();
    for (i, m) in list(json, "meshes").iter().enumerate() {
        let targets = list(m, "primitives").iter().map(|p| list(p, "targets").len()).max().unwrap_or(0);
        if targets == 0 {
            continue;
        }
        // The mesh's names, else its first primitive's that has them (as some exporters write).
        let names_at = |v: &Value| -> Vec<String> {
            v.pointer("/extras/targetNames")
                .and_then(Value::as_array)
                .map(|a| a.iter().filter_map(|n| n.as_str().map(str::to_string)).collect())
                .unwrap_or_default()
        };
        let mut names = names_at(m);
        if names.is_empty() {
            names = list(m, "primitives").iter().map(names_at).find(|n| !n.is_empty()).unwrap_or_default();
        }
        let mesh = m.get("name").and_then(Value::as_str).map_or_else(|| format!("meshes[{i}]"), str::to_string);
        out.sets.push(MorphSet { mesh, targets, names });
    }
    for (i, a) in list(json, "animations").iter().enumerate() {
        let channels = list(a, "channels");
        let weights = |c: &Value| c.pointer("/target/path").and_then(Value::as_str) == Some("weights");
        if !channels.is_empty() && channels.iter().all(weights) {
            out.animations
                .push(a.get("name").and_then(Value::as_str).map_or_else(|| format!("animations[{i}]"), str::to_string));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morph_targets_and_weight_animations_are_listed() {
        let doc = serde_json::json!({
            "meshes": [
                {"name": "Body", "primitives": [{"targets": [{}, {}]}, {"targets": [{}]}],
                 "extras": {"targetNames": ["jawOpen", "blink"]}},
                {"primitives": [{}]},
                {"primitives": [{"targets": [{}]}]}
            ],
            "animations": [
                {"name": "fly", "channels": [{"target": {"path": "weights"}}]},
                {"name": "walk", "channels": [{"target": {"path": "rotation"}}, {"target": {"path": "weights"}}]},
                {"channels": [{"target": {"path": "weights"}}]}
            ]
        });
        let m = morphs(&doc);
        assert_eq!(m.sets.len(), 2);
        assert_eq!(
            m.sets[0],
            MorphSet { mesh: "Body".into(), targets: 2, names: vec!["jawOpen".into(), "blink".into()] }
        );
        assert_eq!(m.sets[1].mesh, "meshes[2]");
        assert_eq!(m.animations, ["fly", "animations[2]"]);
        assert_eq!(morphs(&serde_json::json!({"meshes": 3})), Morphs::default());
    }
}
