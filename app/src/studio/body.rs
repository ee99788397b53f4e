//! The body silhouette: the canonical body with a marker per bone, coloured by its state in the
//! slot's map; clicking a marker edits that bone.

use egui::{Color32, Stroke};
use retarget_core::mapping::{self, AMBIGUOUS, Group, HUMANOID};

use super::viewport::{COL_MAPPED, COL_SELECTED, color32};
use super::{Command, Document, Session, Slot};

/// Where each canonical bone sits in the body silhouette, in metres on a front view of the
/// canonical character (its left on the right of the picture); fingers are drawn from above,
/// three times larger around their hand, so each has room.
fn silhouette_layout() -> &'static [(mapping::Bone, egui::Vec2)] {
    static LAYOUT: std::sync::OnceLock<Vec<(mapping::Bone, egui::Vec2)>> = std::sync::OnceLock::new();
    LAYOUT.get_or_init(|| {
        let s = retarget_core::canonical::skeleton();
        let p = s.rest_positions();
        let at = |name: &str| s.find(name).map(|j| p[j]);
        HUMANOID
            .iter()
            .enumerate()
            .filter_map(|(b, def)| {
                let q = at(def.name)?;
                let v = if def.group == Group::Hand {
                    let hand = at(if def.side == mapping::Side::Left { "leftHand" } else { "rightHand" })?;
                    let d = (q - hand) * 3.0;
                    egui::Vec2::new(hand.x + d.x, hand.y + d.z)
                } else {
                    egui::Vec2::new(q.x, q.y)
                };
                Some((b, v))
            })
            .collect()
    })
}

/// The state of a canonical bone in a slot's map, as the silhouette and the table show it.
fn bone_state(doc: &Document, b: mapping::Bone) -> (Color32, &'static str) {
    let guess = doc.report.bones.iter().find(|g| g.bone == b);
    match doc.map.get(b) {
        None if HUMANOID[b].required => (Color32::from_rgb(255, 110, 100), "missing (required)"),
        None => (Color32::from_gray(95), "not mapped"),
        Some(_) if doc.map.locked[b] => (Color32::from_rgb(235, 235, 245), "set by hand"),
        Some(_) if guess.is_some_and(|g| g.confidence < AMBIGUOUS) => (Color32::from_rgb(255, 170, 80), "ambiguous"),
        Some(_) => (color32(COL_MAPPED), "mapped"),
    }
}

/// The canonical body with a marker per bone coloured by its state (mapped, ambiguous,
/// missing, set by hand); clicking a marker edits that bone.
pub(super) fn silhouette_ui(ui: &mut egui::Ui, session: &Session, doc: &Document, slot: Slot, cmds: &mut Vec<Command>) {
    let layout = silhouette_layout();
    let (min, max) = layout
        .iter()
        .fold((egui::Vec2::splat(f32::INFINITY), egui::Vec2::splat(f32::NEG_INFINITY)), |(a, b), (_, v)| {
            (a.min(*v), b.max(*v))
        });
    let width = ui.available_width().clamp(160.0, 360.0);
    let height = width * 0.62;
    let (rect, _) = ui.allocate_exact_size(egui::Vec2::new(width, height), egui::Sense::hover());
    let span = (max - min).max(egui::Vec2::splat(1e-3));
    let k = ((rect.width() - 16.0) / span.x).min((rect.height() - 16.0) / span.y);
    let centre = (min + max) * 0.5;
    let to_screen = |v: egui::Vec2| rect.center() + egui::Vec2::new((v.x - centre.x) * k, -(v.y - centre.y) * k);
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
    let pos_of = |b: mapping::Bone| layout.iter().find(|(x, _)| *x == b).map(|(_, v)| to_screen(*v));
    for &(b, v) in layout {
        let mut parent = HUMANOID[b].parent.and_then(mapping::bone);
        // Skip optional parents the silhouette does not place (none today), up to the hips.
        while let Some(pb) = parent.filter(|pb| pos_of(*pb).is_none()) {
            parent = HUMANOID[pb].parent.and_then(mapping::bone);
        }
        if let Some(pp) = parent.and_then(pos_of) {
            painter.line_segment([pp, to_screen(v)], Stroke::new(1.5, Color32::from_gray(80)));
        }
    }
    let s = &doc.imported.skeleton;
    for &(b, v) in layout {
        let at = to_screen(v);
        let def = &HUMANOID[b];
        let r = if def.group == Group::Hand { 2.6 } else { 4.0 };
        let (color, state) = bone_state(doc, b);
        let id = ui.scope_id().with(("silhouette", slot.label(), b));
        let resp =
            ui.interact(egui::Rect::from_center_size(at, egui::Vec2::splat(2.0 * r + 3.0)), id, egui::Sense::click());
        let editing = session.selected_bone == Some((slot, b));
        if editing {
            painter.circle_stroke(at, r + 3.0, Stroke::new(2.0, color32(COL_SELECTED)));
        }
        if resp.hovered() {
            painter.circle_stroke(at, r + 2.0, Stroke::new(1.0, Color32::WHITE));
        }
        painter.circle_filled(at, r, color);
        let joint = doc.map.get(b).map_or("(none)".to_string(), |j| s.name(j).to_string());
        let label = def.name;
        resp.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Button, true, format!("body {label}")));
        let resp = resp.on_hover_text(format!("{label} = {joint}\n{state}"));
        if resp.clicked() {
            cmds.push(Command::SelectBone(if editing { None } else { Some((slot, b)) }));
        }
    }
}
