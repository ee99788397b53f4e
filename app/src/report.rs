//! The `inspect` and `map` reports: what a file holds (joint tree, units, axes, rest pose,
//! skins, meshes, clips, warnings) and how its joints map to the canonical humanoid, each as a
//! JSON object (the contract other tools rely on) or as the text the CLI prints.

use retarget_core::{
    Imported, face,
    io::{Format, MeshKind},
    mapping, retarget,
};
use serde_json::json;

/// `map --json` object (the contract other tools rely on).
#[must_use]
pub fn map_json(path: &std::path::Path, im: &Imported, r: &mapping::MappingReport) -> serde_json::Value {
    let s = &im.skeleton;
    let name = |j: Option<usize>| j.map(|j| s.name(j).to_string());
    let mut map = serde_json::Map::new();
    for g in &r.bones {
        if let Some(j) = g.joint {
            map.insert(mapping::HUMANOID[g.bone].name.to_string(), json!(s.name(j)));
        }
    }
    let bones: Vec<serde_json::Value> = r
        .bones
        .iter()
        .filter(|g| g.joint.is_some() || mapping::HUMANOID[g.bone].required)
        .map(|g| {
            json!({
                "bone": mapping::HUMANOID[g.bone].name,
                "joint": name(g.joint),
                "confidence": (g.confidence * 1000.0).round() / 1000.0,
                "runnerUp": name(g.runner_up),
                "reason": g.reason,
            })
        })
        .collect();
    let mut warnings = r.warnings.clone();
    if let Some(why) = &r.reason {
        warnings.insert(0, format!("not a humanoid: {why}"));
    }
    json!({
        "file": path.display().to_string(),
        "humanoid": r.humanoid,
        "map": map,
        "bones": bones,
        "ambiguous": r.ambiguous().iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>(),
        "missingRequired": r.missing_required().iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>(),
        "missingCosts": missing(r).iter().map(|&b| json!({
            "bone": mapping::HUMANOID[b].name,
            "cost": retarget::missing_bone_cost(mapping::HUMANOID[b].name),
        })).collect::<Vec<_>>(),
        "warnings": warnings,
        "face": face_json(&face_map(im, r)),
    })
}

/// The automatic face map of a character with its joint map's jaw.
#[must_use]
pub fn face_map(im: &Imported, r: &mapping::MappingReport) -> face::FaceMap {
    let map = mapping::JointMap::from_report(r);
    face::auto_face_map(&face::FaceSources::from_imported(im, &map))
}

/// The `face` section of `map --json`: a summary and one entry per canonical shape found.
#[must_use]
pub fn face_json(m: &face::FaceMap) -> serde_json::Value {
    let round = |x: f32| (f64::from(x) * 1000.0).round() / 1000.0;
    let entries: Vec<serde_json::Value> = m
        .entries
        .iter()
        .map(|e| {
            json!({
                "shape": e.shape,
                "group": e.group.name(),
                "found": e.found,
                "expression": e.expression,
                "morphs": e.binds.iter().map(|b| json!({"mesh": b.mesh, "target": b.target, "weight": round(b.weight)})).collect::<Vec<_>>(),
                "jaw": e.jaw.map(round),
                "confidence": round(e.confidence),
                "derived": e.derived,
                "reason": e.reason,
                "runnerUp": e.runner_up,
            })
        })
        .collect();
    json!({"summary": m.summary, "entries": entries})
}

/// `map` table: one row per bone, ambiguous rows marked.
#[must_use]
pub fn map_text(path: &std::path::Path, im: &Imported, r: &mapping::MappingReport) -> String {
    use std::fmt::Write as _;
    let s = &im.skeleton;
    let mut o = String::new();
    let _ = writeln!(o, "File:      {}", path.display());
    match &r.reason {
        Some(why) => {
            let _ = writeln!(o, "Humanoid:  no — {why}");
        }
        None => {
            let _ = writeln!(o, "Humanoid:  yes");
        }
    }
    let _ = writeln!(o, "\n  {:<24} {:<32} {:>5}  {:<28} reason", "bone", "joint", "conf", "runner-up");
    for g in &r.bones {
        let def = &mapping::HUMANOID[g.bone];
        if g.joint.is_none() && !def.required {
            continue;
        }
        let flag = match g.joint {
            None => "!",
            Some(_) if g.confidence < mapping::AMBIGUOUS => "?",
            _ => " ",
        };
        let _ = writeln!(
            o,
            "{flag} {:<24} {:<32} {:>5.2}  {:<28} {}",
            def.name,
            g.joint.map_or("-", |j| s.name(j)),
            g.confidence,
            g.runner_up.map_or("-", |j| s.name(j)),
            g.reason
        );
    }
    let amb = r.ambiguous();
    let miss = r.missing_required();
    let _ = writeln!(
        o,
        "\n? ambiguous ({}): {}",
        amb.len(),
        amb.iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        o,
        "! missing required ({}): {}",
        miss.len(),
        miss.iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>().join(", ")
    );
    for b in missing(r) {
        let name = mapping::HUMANOID[b].name;
        let _ = writeln!(o, "  {name}: {}", retarget::missing_bone_cost(name));
    }
    let face = face_map(im, r);
    let _ = writeln!(o, "\nFace: {}", face.summary);
    for e in &face.entries {
        let flag = if e.derived { "~" } else { " " };
        let runner = e.runner_up.as_deref().unwrap_or("-");
        let _ = writeln!(
            o,
            "{flag} {:<12} {:<44} {:>5.2}  {} (runner-up: {runner})",
            e.shape, e.found, e.confidence, e.reason
        );
    }
    for w in &r.warnings {
        let _ = writeln!(o, "warning: {w}");
    }
    o
}

/// The unmapped bones whose absence an artist should know about: the required ones, those
/// retargeting needs and the neck, in profile order.
fn missing(r: &mapping::MappingReport) -> Vec<usize> {
    let worth = |name: &str| retarget::needs(name) || name == "neck";
    r.bones
        .iter()
        .filter(|g| g.joint.is_none() && (mapping::HUMANOID[g.bone].required || worth(mapping::HUMANOID[g.bone].name)))
        .map(|g| g.bone)
        .collect()
}

/// `inspect --json` object.
#[must_use]
pub fn inspect_json(path: &std::path::Path, im: &Imported) -> serde_json::Value {
    let s = &im.skeleton;
    let morphs = im.gltf.as_ref().map(|g| retarget_core::io::gltf::morphs(&g.json)).unwrap_or_default();
    let depths = s.depths();
    let joints: Vec<serde_json::Value> = (0..s.len())
        .map(|j| {
            let mut v = json!({
                "name": s.name(j),
                "parent": s.parent(j).map(|p| s.name(p)),
                "depth": depths[j],
            });
            if let Some(ch) = im.bvh_channels.as_ref().and_then(|c| c.get(j)) {
                v["channels"] = json!(ch.len());
            }
            v
        })
        .collect();
    let rp = im.rest_pose();
    let meshes: Vec<serde_json::Value> = im
        .meshes
        .iter()
        .map(|m| {
            json!({
                "name": m.name,
                "kind": match m.kind { MeshKind::Skinned { .. } => "skinned", MeshKind::Rigid { .. } => "rigid", MeshKind::Static { .. } => "static" },
                "primitives": m.primitives.len(),
                "vertices": m.primitives.iter().map(|p| p.positions.len()).sum::<usize>(),
                "triangles": m.triangle_count(),
            })
        })
        .collect();
    json!({
        "file": path.display().to_string(),
        "format": im.format,
        "jointCount": s.len(),
        "maxDepth": depths.iter().max().copied().unwrap_or(0),
        "joints": joints,
        "units": {
            "unit": im.frame.unit,
            "metresPerUnit": im.frame.metres_per_unit,
            "source": im.frame.unit_source,
            "height": im.frame.height,
            "heightMetres": im.frame.height * im.frame.metres_per_unit,
        },
        "up": { "axis": im.frame.up, "source": im.frame.up_source },
        "forward": { "axis": im.frame.forward, "source": im.frame.forward_source },
        "restPose": {
            "kind": rp.kind,
            "armAngleBelowHorizontalDeg": rp.arm_angle_below_horizontal,
            "source": im.rest.source,
            "nodeVsBindPosition": im.rest.node_vs_bind_position,
            "nodeVsBindDegrees": im.rest.node_vs_bind_degrees,
        },
        "addedRoot": im.added_root,
        "skins": im.skins.iter().map(|k| json!({"name": k.name, "joints": k.joints.len()})).collect::<Vec<_>>(),
        "meshes": meshes,
        "textures": im.textures.len(),
        "clips": im.clips.iter().enumerate().map(|(k, c)| json!({
            "name": c.name(),
            "default": k == 0,
            "still": c.is_still(),
            "frames": c.frame_count(),
            "frameRate": c.frame_rate(),
            "duration": c.duration(),
            "animatedJoints": c.tracks().len(),
        })).collect::<Vec<_>>(),
        "morphTargets": morphs.sets.iter().map(|m| json!({"mesh": m.mesh, "targets": m.targets, "names": m.names})).collect::<Vec<_>>(),
        "morphAnimations": morphs.animations,
        "humanoid": im.humanoid.as_ref().map(|h| json!({
            "source": h.source,
            "bones": h.bones.iter().map(|(b, j)| (b.clone(), json!(j))).collect::<serde_json::Map<_, _>>(),
        })),
        "warnings": im.warnings,
    })
}

/// Deepest indentation of the printed joint tree.
const MAX_INDENT: usize = 40;

/// `inspect` text report.
#[must_use]
pub fn inspect_text(path: &std::path::Path, im: &Imported) -> String {
    use std::fmt::Write as _;
    let s = &im.skeleton;
    let depths = s.depths();
    let mut o = String::new();
    let f = &im.frame;
    let _ = writeln!(o, "File:      {}", path.display());
    let _ = writeln!(o, "Format:    {:?}", im.format);
    let _ = writeln!(o, "Joints:    {} (max depth {})", s.len(), depths.iter().max().copied().unwrap_or(0));
    let _ = writeln!(
        o,
        "Units:     {} ({}), 1 unit = {} m; height {:.3} units = {:.2} m",
        f.unit,
        prov(f.unit_source),
        f.metres_per_unit,
        f.height,
        f.height * f.metres_per_unit
    );
    let _ = writeln!(
        o,
        "Up:        {} ({})   Forward: {} ({})",
        f.up.label(),
        prov(f.up_source),
        f.forward.label(),
        prov(f.forward_source)
    );
    let rp = im.rest_pose();
    let angle = rp.arm_angle_below_horizontal.map_or(String::new(), |a| format!(", arms {a:.1}° below horizontal"));
    let src = match im.rest.source {
        retarget_core::io::RestSource::Offsets => "BVH offsets".to_string(),
        retarget_core::io::RestSource::NodeTransforms => "node transforms".to_string(),
        retarget_core::io::RestSource::InverseBindMatrices => format!(
            "inverse bind matrices (node transforms differ by up to {:.1}% of height, {:.1}°)",
            im.rest.node_vs_bind_position.unwrap_or(0.0) * 100.0,
            im.rest.node_vs_bind_degrees.unwrap_or(0.0)
        ),
    };
    let _ = writeln!(o, "Rest pose: {}{angle}; from {src}", rp.kind.label());
    let _ = writeln!(o, "Skins:     {}", im.skins.len());
    for k in &im.skins {
        let _ = writeln!(o, "  {} ({} joints)", k.name, k.joints.len());
    }
    let tris: usize = im.meshes.iter().map(|m| m.triangle_count()).sum();
    let _ = writeln!(o, "Meshes:    {} ({} triangles, {} textures)", im.meshes.len(), tris, im.textures.len());
    let what = if im.format == Format::Fbx { " (takes; the first is the default: the longest that moves)" } else { "" };
    let _ = writeln!(o, "Clips:     {}{what}", im.clips.len());
    for (k, c) in im.clips.iter().enumerate() {
        let note = match (k, c.is_still()) {
            (_, true) => "  still (animates nothing)",
            (0, false) if im.clips.len() > 1 => "  default",
            _ => "",
        };
        let _ = writeln!(
            o,
            "  {:<32} {:>6} frames  {:>7.2} fps  {:>8.3} s{note}",
            c.name(),
            c.frame_count(),
            c.frame_rate(),
            c.duration()
        );
    }
    let morphs = im.gltf.as_ref().map(|g| retarget_core::io::gltf::morphs(&g.json)).unwrap_or_default();
    if !morphs.sets.is_empty() {
        let (total, meshes) = (morphs.sets.iter().map(|m| m.targets).sum::<usize>(), morphs.sets.len());
        let _ = writeln!(o, "Morphs:    {total} targets on {meshes} mesh{}", if meshes == 1 { "" } else { "es" });
        for m in &morphs.sets {
            let names = if m.names.is_empty() { String::new() } else { format!(": {}", m.names.join(", ")) };
            let _ = writeln!(o, "  {} ({} targets){names}", m.mesh, m.targets);
        }
    }
    if !morphs.animations.is_empty() {
        let _ = writeln!(o, "Morph animations (weights only, not transferred): {}", morphs.animations.join(", "));
    }
    if let Some(h) = &im.humanoid {
        let _ = writeln!(o, "Humanoid:  {} table with {} bones", h.source, h.bones.len());
        for (b, j) in &h.bones {
            let _ = writeln!(o, "  {b:<24} {j}");
        }
    }
    let _ = writeln!(o, "Joint tree:");
    for (j, depth) in depths.iter().enumerate() {
        let ch =
            im.bvh_channels.as_ref().and_then(|c| c.get(j)).map_or(String::new(), |c| format!("  [{} ch]", c.len()));
        // Indentation stops at depth 40 (deeper joints say their depth), so a hostile chain of
        // thousands of joints prints in linear size.
        let deep = if *depth > MAX_INDENT { format!("[depth {depth}] ") } else { String::new() };
        let _ = writeln!(o, "  {}{deep}{}{ch}", "  ".repeat((*depth).min(MAX_INDENT)), s.name(j));
    }
    if im.warnings.is_empty() {
        let _ = writeln!(o, "Warnings:  none");
    } else {
        let _ = writeln!(o, "Warnings:");
        for w in &im.warnings {
            let _ = writeln!(o, "  - {w}");
        }
    }
    o
}

/// How a unit or axis was found, as the text report says it.
fn prov(p: retarget_core::frame::Provenance) -> &'static str {
    match p {
        retarget_core::frame::Provenance::Spec => "format spec",
        retarget_core::frame::Provenance::Detected => "detected",
        retarget_core::frame::Provenance::User => "set by user",
    }
}
