//! The mapping editor: the toolbar (undo, redo, re-run, mirror, filter), the selected bone's
//! editor and the table of canonical bones with their joints.

use egui::Color32;
use retarget_core::mapping::{self, AMBIGUOUS, Group, HUMANOID};

use super::{Command, Document, Session, Slot};

/// View state of the mapping editor (not part of the session: it changes nothing).
#[derive(Default)]
pub(super) struct MapView {
    only_doubtful: bool,
    search: String,
}

/// The mapping editor: toolbar (undo, redo, re-run, mirror, filter), the selected bone's editor
/// (searchable joint list, clear, pick in view), and the table of canonical bones by group.
pub(super) fn map_table_ui(
    ui: &mut egui::Ui,
    session: &Session,
    doc: &Document,
    slot: Slot,
    view: &mut MapView,
    cmds: &mut Vec<Command>,
) {
    map_toolbar(ui, session, slot, view, cmds);
    // The selected bone's editor.
    if let Some((sl, bone)) = session.selected_bone
        && sl == slot
    {
        bone_editor(ui, session, doc, slot, bone, view, cmds);
    }
    let groups = [
        (Group::Torso, "Torso"),
        (Group::Head, "Head"),
        (Group::Arm, "Arms"),
        (Group::Hand, "Hands"),
        (Group::Leg, "Legs"),
    ];
    // One grid for all groups, so the columns line up; each group starts with a heading row.
    egui::Grid::new(("map_table", slot.label())).num_columns(3).striped(true).show(ui, |ui| {
        for (group, title) in groups {
            let rows: Vec<usize> = (0..HUMANOID.len())
                .filter(|&b| HUMANOID[b].group == group)
                .filter(|&b| {
                    let guess = doc.report.bones.iter().find(|g| g.bone == b);
                    let mapped = doc.map.get(b);
                    let doubtful = !doc.map.locked[b]
                        && (guess.is_some_and(|g| g.joint.is_some() && g.confidence < AMBIGUOUS)
                            || (mapped.is_none() && HUMANOID[b].required));
                    if view.only_doubtful {
                        doubtful
                    } else {
                        mapped.is_some() || HUMANOID[b].required || doc.map.locked[b]
                    }
                })
                .collect();
            if rows.is_empty() {
                continue;
            }
            ui.label(egui::RichText::new(title).small().strong());
            ui.end_row();
            for b in rows {
                map_row(ui, session, doc, slot, b, cmds);
            }
        }
    });
}

/// One bone of the mapping table: the bone (click to edit), its joint (click to select), the
/// confidence (100 % when set by hand), with the reason and runner-up on hover.
fn map_row(ui: &mut egui::Ui, session: &Session, doc: &Document, slot: Slot, b: usize, cmds: &mut Vec<Command>) {
    let s = &doc.imported.skeleton;
    let def = &HUMANOID[b];
    let guess = doc.report.bones.iter().find(|g| g.bone == b);
    let mapped = doc.map.get(b);
    let hand = doc.map.locked[b];
    let confidence = if hand { 1.0 } else { guess.map_or(0.0, |g| g.confidence) };
    let (text, color) = match mapped {
        None => ("missing".to_string(), Color32::from_rgb(255, 110, 100)),
        Some(j) if !hand && confidence < AMBIGUOUS => (s.name(j).to_string(), Color32::from_rgb(255, 170, 80)),
        Some(j) => (s.name(j).to_string(), ui.visuals().text_color()),
    };
    let guessed = doc.report.joint(b);
    let differs = hand && guessed != mapped;
    let mut reason = if differs {
        format!("set by hand; the automatic guess is {}", guessed.map_or("none", |j| s.name(j)))
    } else if hand {
        "set by hand".to_string()
    } else {
        guess.map_or(String::new(), |g| {
            let runner = g.runner_up.map_or(String::new(), |r| format!("\nrunner-up: {}", s.name(r)));
            format!("{}{runner}", g.reason)
        })
    };
    if mapped.is_none() {
        reason = format!("{reason}\nUnmapped: {}", retarget_core::retarget::missing_bone_cost(def.name));
    }
    let editing = session.selected_bone == Some((slot, b));
    let label = if differs {
        format!("{} (hand ≠ guess)", def.name)
    } else if hand {
        format!("{} (hand)", def.name)
    } else {
        def.name.to_string()
    };
    if ui
        .selectable_label(editing, egui::RichText::new(label).color(color))
        .on_hover_text(format!("{reason}\nClick to change"))
        .clicked()
    {
        cmds.push(Command::SelectBone(if editing { None } else { Some((slot, b)) }));
    }
    let is_sel = mapped.is_some() && session.selected == mapped.map(|j| (slot, j));
    if ui.selectable_label(is_sel, egui::RichText::new(&text).color(color)).on_hover_text(&reason).clicked() {
        cmds.push(Command::Select(mapped.map(|j| (slot, j))));
    }
    ui.add(egui::ProgressBar::new(confidence).desired_width(60.0).text(format!("{:.0}%", confidence * 100.0)))
        .on_hover_text(reason);
    ui.end_row();
}

/// The map toolbar: undo, redo, re-run the automatic map, mirror, swap sides, the
/// doubtful-only filter, and importing or exporting the map (our file or an engine's preset).
fn map_toolbar(ui: &mut egui::Ui, session: &Session, slot: Slot, view: &mut MapView, cmds: &mut Vec<Command>) {
    ui.horizontal_wrapped(|ui| {
        let undo = session.undo.last().map(|e| e.label.clone());
        let redo = session.redo.last().map(|e| e.label.clone());
        if ui
            .add_enabled(undo.is_some(), egui::Button::new("Undo"))
            .on_hover_text(undo.map_or("Nothing to undo".into(), |l| format!("Undo {l} (Ctrl+Z)")))
            .clicked()
        {
            cmds.push(Command::Undo);
        }
        if ui
            .add_enabled(redo.is_some(), egui::Button::new("Redo"))
            .on_hover_text(redo.map_or("Nothing to redo".into(), |l| format!("Redo {l} (Ctrl+Shift+Z)")))
            .clicked()
        {
            cmds.push(Command::Redo);
        }
        if ui.button("Re-run auto map").on_hover_text("Guess again, keeping the bones you set by hand").clicked() {
            cmds.push(Command::Rerun(slot));
        }
        if ui
            .button("Mirror left to right")
            .on_hover_text("Set each right bone to the mirror image of the left one")
            .clicked()
        {
            cmds.push(Command::MirrorLeftToRight(slot));
        }
        if ui
            .button("Swap left and right")
            .on_hover_text("Exchange every left bone's joint with its right twin's (for a map whose sides are swapped)")
            .clicked()
        {
            cmds.push(Command::SwapSides(slot));
        }
        ui.checkbox(&mut view.only_doubtful, "Only doubtful");
    });
    ui.horizontal(|ui| {
        if ui
            .button("Import map…")
            .on_hover_text("A mapping file, a Unity HumanTemplate (.ht), a Godot BoneMap (.tres) or a VRM's own table")
            .clicked()
            && let Some(p) = rfd::FileDialog::new()
                .add_filter("Maps and presets", &["json", "ht", "tres", "vrm", "glb", "gltf", "vrma"])
                .pick_file()
        {
            cmds.push(Command::ImportMap(slot, p));
        }
        if ui
            .button("Export map…")
            .on_hover_text("As a Unity HumanTemplate (.ht), a Godot BoneMap (.tres), a VRM 1.0 avatar (.vrm) or a mapping file (.map.json)")
            .clicked()
        {
            let stem = session
                .doc(slot)
                .and_then(|d| d.path.file_stem())
                .map_or_else(|| "character".into(), |s| s.to_string_lossy().into_owned());
            if let Some(p) = rfd::FileDialog::new()
                .set_file_name(format!("{stem}.ht"))
                .add_filter("Unity HumanTemplate", &["ht"])
                .add_filter("Godot BoneMap", &["tres"])
                .add_filter("VRM 1.0 avatar", &["vrm"])
                .add_filter("Mapping file", &["json"])
                .save_file()
            {
                cmds.push(Command::ExportMap(slot, p));
            }
        }
    });
}

/// The selected bone's editor: its joint from a searchable list, clear, pick in view, done.
fn bone_editor(
    ui: &mut egui::Ui,
    session: &Session,
    doc: &Document,
    slot: Slot,
    bone: mapping::Bone,
    view: &mut MapView,
    cmds: &mut Vec<Command>,
) {
    let s = &doc.imported.skeleton;
    let name = HUMANOID[bone].name;
    let current = doc.map.get(bone).map_or("(none)".to_string(), |j| s.name(j).to_string());
    ui.group(|ui| {
        ui.horizontal(|ui| {
            ui.strong(name);
            ui.label("=");
            egui::ComboBox::from_id_salt(("assign", slot.label()))
                .selected_text(current)
                .height(360.0)
                .show_ui(ui, |ui| {
                    // Typing goes straight into the search as soon as the list opens.
                    let search = ui.add(egui::TextEdit::singleline(&mut view.search).hint_text("search joints"));
                    if !search.has_focus() {
                        search.request_focus();
                    }
                    let needle = view.search.to_lowercase();
                    for j in 0..s.len() {
                        if !needle.is_empty() && !s.name(j).to_lowercase().contains(&needle) {
                            continue;
                        }
                        if ui.selectable_label(doc.map.get(bone) == Some(j), s.name(j)).clicked() {
                            cmds.push(Command::Assign { slot, bone, joint: Some(j) });
                        }
                    }
                })
                .response
                .widget_info(|| egui::WidgetInfo::labeled(egui::Role::ComboBox, true, format!("Joint for {name}")));
        });
        ui.horizontal(|ui| {
            if ui.button("Clear").clicked() {
                cmds.push(Command::Assign { slot, bone, joint: None });
            }
            let picking = session.pick_mode;
            if ui
                .add(egui::Button::selectable(picking, "Pick in view"))
                .on_hover_text("Then click a joint in the viewport")
                .clicked()
            {
                cmds.push(Command::SetPickMode(!picking));
            }
            if ui.button("Done").clicked() {
                cmds.push(Command::SelectBone(None));
            }
        });
    });
}
