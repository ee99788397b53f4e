//! The face map in the side panel: one row per canonical face shape with what makes it on this
//! character (a VRM expression, morph targets, the jaw), a confidence bar, `~` where it was
//! approximated from other shapes, the reason and runner-up on hover, and a menu to choose the
//! morph target by hand (or none, or the automatic choice again), each choice one undoable edit.

use retarget_core::face::{FACE_SHAPES, FaceGroup};

use super::{Command, Slot, session::Document};

/// Confidence below which an entry is shown as doubtful.
const DOUBTFUL: f32 = 0.6;

/// The face map table of `doc`.
pub(super) fn face_table_ui(ui: &mut egui::Ui, doc: &Document, slot: Slot, cmds: &mut Vec<Command>) {
    let (sources, face) = &doc.face;
    ui.add(egui::Label::new(egui::RichText::new(&face.summary).small()).wrap());
    if sources.targets.is_empty() && sources.expressions.is_empty() && face.is_empty() {
        return;
    }
    let names: Vec<String> = sources.named_targets().into_iter().map(|(n, _)| n).collect();
    let weak = ui.visuals().weak_text_color();
    let warn = egui::Color32::from_rgb(0xe0, 0x9a, 0x3c);
    // One grid, so the columns line up across the groups.
    egui::Grid::new(("face_table", slot.label())).num_columns(4).striped(true).show(ui, |ui| {
        for group in [FaceGroup::Viseme, FaceGroup::Blink, FaceGroup::Emotion, FaceGroup::Jaw, FaceGroup::Look] {
            ui.label(egui::RichText::new(group_title(group)).small().strong());
            ui.end_row();
            for shape in FACE_SHAPES.iter().filter(|s| s.group == group) {
                let entry = face.get(shape.name);
                let hand = doc.map.face.get(shape.name);
                let name =
                    if entry.is_some_and(|e| e.derived) { format!("~ {}", shape.name) } else { shape.name.to_string() };
                ui.label(name).on_hover_text(shape.about);
                let shown = match (entry, hand) {
                    (Some(e), _) => e.found.clone(),
                    (None, Some(_)) => "none (set by hand)".into(),
                    (None, None) => "—".into(),
                };
                let combo = egui::ComboBox::from_id_salt(("face_pick", slot.label(), shape.name))
                    .width(170.0)
                    .selected_text(egui::RichText::new(shown).small())
                    .show_ui(ui, |ui| {
                        if ui.selectable_label(hand.is_none(), "Automatic").clicked() {
                            cmds.push(Command::SetFace { slot, shape: shape.name, target: None });
                        }
                        if ui.selectable_label(hand.is_some_and(String::is_empty), "None").clicked() {
                            cmds.push(Command::SetFace { slot, shape: shape.name, target: Some(String::new()) });
                        }
                        for n in &names {
                            if ui.selectable_label(hand == Some(n), n).clicked() {
                                cmds.push(Command::SetFace { slot, shape: shape.name, target: Some(n.clone()) });
                            }
                        }
                    });
                if let Some(e) = entry {
                    let mut tip = e.reason.clone();
                    if let Some(r) = &e.runner_up {
                        tip += &format!("\nrunner-up: {r}");
                    }
                    combo.response.on_hover_text(tip);
                    let color = if e.confidence < DOUBTFUL { warn } else { ui.visuals().selection.bg_fill };
                    ui.add(egui::ProgressBar::new(e.confidence).desired_width(48.0).fill(color));
                    ui.label(egui::RichText::new(format!("{:.2}", e.confidence)).small().color(weak));
                } else {
                    ui.label("");
                    ui.label("");
                }
                ui.end_row();
            }
        }
    });
}

fn group_title(g: FaceGroup) -> &'static str {
    match g {
        FaceGroup::Viseme => "Visemes",
        FaceGroup::Blink => "Blinks",
        FaceGroup::Emotion => "Emotions",
        FaceGroup::Jaw => "Jaw",
        FaceGroup::Look => "Looks",
    }
}
