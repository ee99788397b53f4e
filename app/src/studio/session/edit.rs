//! Joint-map edits (assign, clear, re-run the automatic map, mirror, swap sides, import a map
//! or an engine's preset) and their undo and redo; exporting the map as a preset.

use retarget_core::mapping::{self, HUMANOID, JointMap};

use super::{Document, Session, Slot, Status};

/// One change to a slot's joint map, as kept for undo and redo.
#[derive(Clone, Debug, PartialEq)]
pub struct MapEdit {
    /// Which slot.
    pub slot: Slot,
    /// What it does, for the status line (`assign leftToes = Bip01 L Toe1`).
    pub label: String,
    /// The map before.
    pub before: JointMap,
    /// The map after.
    pub after: JointMap,
}

impl Session {
    /// Maps a canonical bone to a joint, or clears it (`None`); the bone becomes hand-set.
    pub(super) fn assign(&mut self, slot: Slot, bone: mapping::Bone, joint: Option<usize>) {
        let Some(doc) = self.doc(slot) else { return };
        if joint.is_some_and(|j| j >= doc.imported.skeleton.len()) {
            return;
        }
        let mut m = doc.map.clone();
        // A joint stands for one bone: taking it from another bone clears that one.
        if let Some(j) = joint {
            for (b, slot_j) in m.joints.iter_mut().enumerate() {
                if *slot_j == Some(j) && b != bone {
                    *slot_j = None;
                }
            }
        }
        m.joints[bone] = joint;
        m.locked[bone] = true;
        let name = HUMANOID[bone].name;
        let label = match joint {
            Some(j) => format!("{name} = {}", doc.imported.skeleton.name(j)),
            None => format!("cleared {name}"),
        };
        self.pick_mode = false;
        self.selected = joint.map(|j| (slot, j));
        self.change_map(slot, label, m);
    }

    /// Sets the morph target of a canonical face shape (`Some("")`: none) or gives it back to the
    /// automatic face map (`None`).
    pub(super) fn set_face(&mut self, slot: Slot, shape: &'static str, target: Option<String>) {
        let Some(doc) = self.doc(slot) else { return };
        let mut m = doc.map.clone();
        let label = match &target {
            None => format!("face {shape}: automatic"),
            Some(t) if t.is_empty() => format!("face {shape}: none"),
            Some(t) => format!("face {shape} = {t}"),
        };
        match target {
            None => {
                m.face.remove(shape);
            }
            Some(t) => {
                m.face.insert(shape.to_string(), t);
            }
        }
        self.change_map(slot, label, m);
    }

    /// Runs the automatic map again, keeping hand-set bones (and their joints).
    pub(super) fn rerun(&mut self, slot: Slot) {
        let Some(doc) = self.doc(slot) else { return };
        let auto = JointMap::from_report(&mapping::auto_map_imported(&doc.imported));
        let mut m = doc.map.clone();
        let kept: Vec<usize> = (0..m.joints.len()).filter(|&b| m.locked[b]).filter_map(|b| m.joints[b]).collect();
        for b in 0..m.joints.len() {
            if !m.locked[b] {
                m.joints[b] = auto.joints[b].filter(|j| !kept.contains(j));
            }
        }
        self.change_map(slot, "re-ran the automatic map, keeping hand-set bones".into(), m);
    }

    /// Sets each right-side bone to the mirror image of its left-side bone.
    pub(super) fn mirror_left_to_right(&mut self, slot: Slot) {
        let Some(doc) = self.doc(slot) else { return };
        let m = mirrored(doc);
        self.change_map(slot, "mirrored the left side to the right".into(), m);
    }

    /// Exchanges every left-side bone's joint with its right-side twin's. Both bones of a pair that
    /// moves become hand-set, so a re-run of the automatic map keeps the artist's sides.
    pub(super) fn swap_sides(&mut self, slot: Slot) {
        let Some(doc) = self.doc(slot) else { return };
        let m = swapped(&doc.map);
        self.change_map(slot, "swapped left and right".into(), m);
    }

    /// Reads a map from `path` and puts it in use as one edit. A preset's bones (Unity, Godot,
    /// VRM) become hand-set, so a re-run keeps them; our own file keeps its hand-set list.
    pub(super) fn import_map(&mut self, slot: Slot, path: &std::path::Path) {
        let Some(doc) = self.doc(slot) else { return };
        let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
        let mut m = match crate::job::read_map_file(path, &doc.imported) {
            Ok(m) => m,
            Err(crate::job::MapRead::Unreadable(msg) | crate::job::MapRead::Unfit(msg)) => {
                self.status = Some(Status { text: format!("Could not import the map: {msg}"), is_error: true });
                return;
            }
        };
        if !name.to_ascii_lowercase().ends_with(".json") {
            for b in 0..m.joints.len() {
                m.locked[b] = m.joints[b].is_some();
            }
        }
        let differ = disagreements(doc, &m);
        let label = format!("imported the map from {name}");
        self.change_map(slot, label.clone(), m);
        let text = if differ.is_empty() {
            format!("Map: {label}; it agrees with the automatic guess")
        } else {
            format!(
                "Map: {label}; {} bone{} differ from the automatic guess: {}",
                differ.len(),
                if differ.len() == 1 { "" } else { "s" },
                differ.iter().map(|&b| HUMANOID[b].name).collect::<Vec<_>>().join(", ")
            )
        };
        self.status = Some(Status { text, is_error: false });
    }

    /// Writes the map in use to `path` in the format its name says; a `.vrm` is the character
    /// as a VRM 1.0 avatar with the map as its humanoid table.
    pub(super) fn export_map(&mut self, slot: Slot, path: &std::path::Path) {
        let Some(doc) = self.doc(slot) else { return };
        let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        if name.to_ascii_lowercase().ends_with(".vrm") {
            let meta = retarget_core::avatar::VrmMeta {
                name: doc.path.file_stem().map_or_else(|| "avatar".into(), |s| s.to_string_lossy().into_owned()),
                ..retarget_core::avatar::VrmMeta::default()
            };
            self.status = Some(match retarget_core::avatar::export_vrm(&doc.imported, &doc.map, &meta) {
                Err(e) => Status { text: format!("Cannot write {name}: {e}"), is_error: true },
                Ok(w) => match crate::save::write_atomic(path, &w.bytes) {
                    Err(e) => Status { text: format!("{}: cannot write: {e}", path.display()), is_error: true },
                    Ok(()) => Status {
                        text: format!(
                            "Wrote {name}: a VRM 1.0 avatar in a T-pose facing +Z{} (meta: VRM's restrictive defaults; `retarget vrm --meta` sets the licence)",
                            w.warnings.first().map_or(String::new(), |x| format!("; {x}"))
                        ),
                        is_error: false,
                    },
                },
            });
            return;
        }
        let format = mapping::presets::PresetFormat::from_file_name(&name);
        let asset = doc.path.file_stem().map_or_else(|| "character".into(), |s| s.to_string_lossy().into_owned());
        let text = format.write(&doc.imported.skeleton, &doc.map, &asset);
        let missing = doc.map.missing_required();
        self.status = Some(match crate::save::write_atomic(path, text.as_bytes()) {
            Err(e) => Status { text: format!("{}: cannot write the map: {e}", path.display()), is_error: true },
            Ok(()) if format != mapping::presets::PresetFormat::MapJson && !missing.is_empty() => Status {
                text: format!(
                    "Wrote {name}; the engine also requires {}, which the map leaves out",
                    missing.iter().map(|&b| HUMANOID[b].name).collect::<Vec<_>>().join(", ")
                ),
                is_error: true,
            },
            Ok(()) => Status { text: format!("Wrote the map to {name}"), is_error: false },
        });
    }

    /// Undoes the last map edit.
    pub(super) fn undo(&mut self) {
        if let Some(e) = self.undo.pop() {
            let label = format!("Undid: {}", e.label);
            self.set_map(e.slot, e.before.clone());
            self.redo.push(e);
            self.status = Some(Status { text: label, is_error: false });
        }
    }

    /// Redoes the last undone map edit.
    pub(super) fn redo(&mut self) {
        if let Some(e) = self.redo.pop() {
            let label = format!("Redid: {}", e.label);
            self.set_map(e.slot, e.after.clone());
            self.undo.push(e);
            self.status = Some(Status { text: label, is_error: false });
        }
    }

    /// Records an edit (for undo) and applies it.
    pub(super) fn change_map(&mut self, slot: Slot, label: String, after: JointMap) {
        let Some(doc) = self.doc(slot) else { return };
        if doc.map == after {
            return;
        }
        let before = doc.map.clone();
        self.undo.push(MapEdit { slot, label: label.clone(), before, after: after.clone() });
        self.redo.clear();
        self.set_map(slot, after);
        if !self.status.as_ref().is_some_and(|s| s.is_error) {
            self.status = Some(Status { text: format!("Map: {label}"), is_error: false });
        }
    }

    /// Puts a map in use: retargets again and saves the sidecar (atomically).
    pub(super) fn set_map(&mut self, slot: Slot, map: JointMap) {
        let doc = match slot {
            Slot::Source => self.source.as_mut(),
            Slot::Target => self.target.as_mut(),
        };
        let Some(doc) = doc else { return };
        doc.map = map;
        doc.face = retarget_core::face::face_map_of(&doc.imported, &doc.map);
        if let Some(sc) = &doc.sidecar {
            let text = mapping::MapFile::new(&doc.imported.skeleton, &doc.map).to_json();
            if let Err(e) = crate::save::write_atomic(sc, text.as_bytes()) {
                self.status =
                    Some(Status { text: format!("{}: cannot save the map: {e}", sc.display()), is_error: true });
            }
        }
        self.rebuild_preview();
        if slot == Slot::Source {
            self.library_source_changed();
        }
    }
}

/// The bones where `m` and the automatic guess of `doc` name different joints.
#[must_use]
pub fn disagreements(doc: &Document, m: &JointMap) -> Vec<mapping::Bone> {
    (0..HUMANOID.len()).filter(|&b| m.get(b) != doc.report.joint(b)).collect()
}

/// Every left-side bone with its right-side twin, in profile order.
fn left_right_pairs() -> impl Iterator<Item = (mapping::Bone, mapping::Bone)> {
    (0..HUMANOID.len())
        .filter(|&b| HUMANOID[b].name.starts_with("left"))
        .map(|b| (b, mapping::profile::mirror(b)))
        .filter(|(b, rb)| b != rb)
}

/// The map with each left-side bone's joint exchanged with its right-side twin's; a pair where
/// either side has a joint becomes hand-set.
fn swapped(map: &JointMap) -> JointMap {
    let mut m = map.clone();
    for (b, rb) in left_right_pairs() {
        if m.joints[b].is_none() && m.joints[rb].is_none() {
            continue;
        }
        m.joints.swap(b, rb);
        m.locked[b] = true;
        m.locked[rb] = true;
    }
    m
}

/// The map with every right-side bone set to the mirror image (across the character's mid
/// plane, in the rest pose) of its left-side bone's joint.
fn mirrored(doc: &Document) -> JointMap {
    let s = &doc.imported.skeleton;
    let p = s.rest_positions();
    let mut m = doc.map.clone();
    // The mid plane: through the hips, across the character's left-right axis.
    let (Some(l), Some(r)) =
        (mapping::bone("leftUpperLeg").and_then(|b| m.get(b)), mapping::bone("rightUpperLeg").and_then(|b| m.get(b)))
    else {
        return m;
    };
    let axis = (p[l] - p[r]).normalize_or_zero();
    let mid = (p[l] + p[r]) * 0.5;
    for (b, rb) in left_right_pairs() {
        let Some(j) = m.get(b) else { continue };
        let q = p[j] - axis * (2.0 * (p[j] - mid).dot(axis));
        let best = (0..s.len())
            .filter(|&k| k != j)
            .min_by(|&a, &c| p[a].distance_squared(q).total_cmp(&p[c].distance_squared(q)));
        if let Some(k) = best {
            m.joints[rb] = Some(k);
            m.locked[rb] = true;
        }
    }
    m
}
