//! The humanoid bone tables of VRM 0.x (`VRM`), VRM 1.0 (`VRMC_vrm`) and VRMA (`VRMC_vrm_animation`).

use std::collections::HashMap;

use serde::Serialize;
use serde_json::Value;

use crate::{io::Format, skeleton::Skeleton};

/// A file's own humanoid table, with VRM 1.0 bone names.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HumanoidTable {
    /// `VRM 0.x`, `VRM 1.0` or `VRMA`.
    pub source: String,
    /// (VRM 1.0 bone name, joint name), in file order.
    pub bones: Vec<(String, String)>,
}

impl HumanoidTable {
    /// Joint name for a VRM 1.0 bone name.
    #[must_use]
    pub fn joint(&self, bone: &str) -> Option<&str> {
        self.bones.iter().find(|(b, _)| b == bone).map(|(_, j)| j.as_str())
    }
}

/// VRM 0.x thumb names become VRM 1.0 names: 0.x proximal is 1.0 metacarpal, and so on.
fn vrm0_to_vrm1(bone: &str) -> String {
    for side in ["left", "right"] {
        if let Some(rest) = bone.strip_prefix(side).and_then(|r| r.strip_prefix("Thumb")) {
            let new = match rest {
                "Proximal" => "Metacarpal",
                "Intermediate" => "Proximal",
                other => other,
            };
            return format!("{side}Thumb{new}");
        }
    }
    bone.to_string()
}

/// Reads the table, if any, and refines the format (`.glb` holding VRM becomes [`Format::Vrm`]).
pub(super) fn read(
    json: &Value,
    node_to_joint: &HashMap<usize, usize>,
    skeleton: &Skeleton,
    format: Format,
    warnings: &mut Vec<String>,
) -> (Format, Option<HumanoidTable>) {
    let ext = json.get("extensions");
    let mut entries: Vec<(String, u64)> = Vec::new();
    let (fmt, source) = if let Some(v) = ext.and_then(|e| e.get("VRMC_vrm")) {
        if let Some(map) = v.pointer("/humanoid/humanBones").and_then(Value::as_object) {
            for (bone, b) in map {
                if let Some(n) = b.get("node").and_then(Value::as_u64) {
                    entries.push((bone.clone(), n));
                }
            }
        }
        (Format::Vrm, "VRM 1.0")
    } else if let Some(v) = ext.and_then(|e| e.get("VRM")) {
        if let Some(list) = v.pointer("/humanoid/humanBones").and_then(Value::as_array) {
            for b in list {
                if let (Some(bone), Some(n)) =
                    (b.get("bone").and_then(Value::as_str), b.get("node").and_then(Value::as_u64))
                {
                    entries.push((vrm0_to_vrm1(bone), n));
                }
            }
        }
        (Format::Vrm, "VRM 0.x")
    } else if let Some(v) = ext.and_then(|e| e.get("VRMC_vrm_animation")) {
        if let Some(map) = v.pointer("/humanoid/humanBones").and_then(Value::as_object) {
            for (bone, b) in map {
                if let Some(n) = b.get("node").and_then(Value::as_u64) {
                    entries.push((bone.clone(), n));
                }
            }
        }
        (Format::Vrma, "VRMA")
    } else {
        let f = if matches!(format, Format::Vrm | Format::Vrma) { Format::Glb } else { format };
        return (f, None);
    };
    let mut bones = Vec::new();
    for (bone, node) in entries {
        match usize::try_from(node).ok().and_then(|n| node_to_joint.get(&n)) {
            Some(&j) => bones.push((bone, skeleton.name(j).to_string())),
            None => {
                warnings.push(format!("{source} humanoid bone {bone:?} refers to nodes[{node}], which is not a joint"))
            }
        }
    }
    (fmt, Some(HumanoidTable { source: source.to_string(), bones }))
}
