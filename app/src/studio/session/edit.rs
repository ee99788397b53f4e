//! Joint-map edits (assign, clear, re-run the automatic map, mirror) and their undo and redo.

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
        if let Some(sc) = &doc.sidecar {
            let text = mapping::MapFile::new(&doc.imported.skeleton, &doc.map).to_json();
            if let Err(e) = crate::save::write_atomic(sc, text.as_bytes()) {
                self.status =
                    Some(Status { text: format!("{}: cannot save the map: {e}", sc.display()), is_error: true });
            }
        }
        self.rebuild_preview();
    }
}

/// The map with every right-side bone set to the mirror image (across the character's mid
/// plane, in the rest pose) of its left-side bone's joint.
pub(super) fn mirrored(doc: &Document) -> JointMap {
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
    for (b, def) in HUMANOID.iter().enumerate() {
        let Some(rest) = def.name.strip_prefix("left") else { continue };
        let Some(rb) = mapping::bone(&format!("right{rest}")) else { continue };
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
