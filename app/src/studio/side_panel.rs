//! The side panel: the slot switcher and, for the slot shown, its file facts, the body
//! silhouette, the joint map, the face map and the joint tree.

use super::body::silhouette_ui;
use super::face_table::face_table_ui;
use super::map_table::map_table_ui;
use super::{Command, Slot, StudioApp};

impl StudioApp {
    /// The side panel: the slot switcher, then the shown slot's file facts, body, joint map and
    /// joint tree.
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        if self.session.source.is_none() && self.session.target.is_none() && self.session.library.is_none() {
            ui.add_space(8.0);
            ui.label("No file open.");
            ui.label(
                "Open a motion (source) and a character (target), drop files here, or pass them on the command line.",
            );
            return;
        }
        ui.horizontal(|ui| {
            if self.session.library.is_some()
                && ui.add(egui::Button::selectable(self.session.library_shown, "Library")).clicked()
            {
                cmds.push(Command::ShowLibrary);
            }
            for slot in [Slot::Source, Slot::Target] {
                let on = self.session.active == Some(slot) && !self.session.library_shown;
                if ui
                    .add_enabled(self.session.doc(slot).is_some(), egui::Button::selectable(on, slot.label()))
                    .clicked()
                {
                    cmds.push(Command::Show(slot));
                }
            }
        });
        ui.separator();
        if self.session.library_shown && self.session.library.is_some() {
            self.library_panel(ui, cmds);
            return;
        }
        let Some(slot) = self.session.active else { return };
        let Some(doc) = self.session.doc(slot) else { return };
        let im = &doc.imported;
        let f = &im.frame;
        let partial = doc.report.bones.iter().any(|g| g.joint.is_some());
        egui::ScrollArea::vertical().id_salt("side_scroll").auto_shrink([false, false]).show(ui, |ui| {
            egui::CollapsingHeader::new("File").id_salt(("file", slot.label())).default_open(true).show(ui, |ui| {
                egui::Grid::new("file_facts").num_columns(2).striped(true).show(ui, |ui| {
                    let rows = [
                        ("Format", format!("{:?}", im.format)),
                        ("Joints", im.skeleton.len().to_string()),
                        ("Units", format!("{} ({:.2} m tall)", f.unit, f.height * f.metres_per_unit)),
                        ("Up / forward", format!("{} / {}", f.up.label(), f.forward.label())),
                        ("Rest pose", im.rest_pose().kind.label().to_string()),
                        ("Clips", im.clips.len().to_string()),
                        (
                            "Humanoid",
                            if doc.report.humanoid {
                                format!("yes, {} ambiguous", doc.report.ambiguous().len())
                            } else if doc.is_humanoid() {
                                "yes, completed by hand".into()
                            } else if partial {
                                "no: partial map".into()
                            } else {
                                "no".into()
                            },
                        ),
                    ];
                    for (k, v) in rows {
                        ui.label(k);
                        ui.label(v);
                        ui.end_row();
                    }
                });
                if !doc.report.humanoid {
                    not_humanoid_ui(ui, doc);
                }
            });
            if doc.report.humanoid || partial {
                egui::CollapsingHeader::new("Body").id_salt(("body", slot.label())).default_open(true).show(ui, |ui| {
                    silhouette_ui(ui, &self.session, doc, slot, cmds);
                });
            }
            egui::CollapsingHeader::new("Joint map").id_salt(("map", slot.label())).default_open(true).show(ui, |ui| {
                map_table_ui(ui, &self.session, doc, slot, &mut self.map_view, cmds);
            });
            let has_face = !doc.face.1.is_empty();
            egui::CollapsingHeader::new("Face").id_salt(("face", slot.label())).default_open(has_face).show(ui, |ui| {
                face_table_ui(ui, doc, slot, cmds);
            });
            egui::CollapsingHeader::new("Joints").id_salt(("joints", slot.label())).default_open(false).show(
                ui,
                |ui| {
                    joint_tree_ui(ui, &im.skeleton, 0, 0, slot, self.session.selected, cmds);
                },
            );
        });
    }
}

/// Deepest nesting of the joint tree; below it a subtree is listed flat with its depths, so a
/// hostile chain of thousands of joints neither recurses without bound nor nests without end.
const MAX_TREE_DEPTH: usize = 24;

#[allow(clippy::too_many_arguments)]
fn joint_tree_ui(
    ui: &mut egui::Ui,
    skel: &retarget_core::Skeleton,
    j: usize,
    depth: usize,
    slot: Slot,
    selected: Option<(Slot, usize)>,
    cmds: &mut Vec<Command>,
) {
    if depth >= MAX_TREE_DEPTH {
        let mut stack = vec![(j, depth)];
        while let Some((k, d)) = stack.pop() {
            let is_sel = selected == Some((slot, k));
            if ui.selectable_label(is_sel, format!("[depth {d}] {}", skel.name(k))).clicked() {
                cmds.push(Command::Select(Some((slot, k))));
            }
            let kids: Vec<usize> = skel.children(k).collect();
            stack.extend(kids.into_iter().rev().map(|c| (c, d + 1)));
        }
        return;
    }
    let children: Vec<usize> = skel.children(j).collect();
    let is_sel = selected == Some((slot, j));
    if children.is_empty() {
        ui.horizontal(|ui| {
            ui.add_space(18.0);
            if ui.selectable_label(is_sel, skel.name(j)).clicked() {
                cmds.push(Command::Select(Some((slot, j))));
            }
        });
        return;
    }
    let id = ui.make_persistent_id(("joint", slot.label(), j));
    let mut clicked = false;
    egui::collapsing_header::CollapsingState::load_with_default_open(ui.ctx(), id, true)
        .show_header(ui, |ui| clicked = ui.selectable_label(is_sel, skel.name(j)).clicked())
        .body(|ui| {
            for c in children {
                joint_tree_ui(ui, skel, c, depth + 1, slot, selected, cmds);
            }
        });
    if clicked {
        cmds.push(Command::Select(Some((slot, j))));
    }
}

/// Why the automatic map found no humanoid, and for a partial map which required bones are still
/// missing and what each costs: the artist maps those by hand.
fn not_humanoid_ui(ui: &mut egui::Ui, doc: &crate::studio::session::Document) {
    let why = doc.report.reason.as_deref().unwrap_or("the humanoid test failed");
    ui.add(egui::Label::new(egui::RichText::new(why).small()).wrap());
    let missing = doc.map.missing_required();
    if doc.report.bones.iter().any(|g| g.joint.is_some()) && !missing.is_empty() {
        ui.label(egui::RichText::new("Still to map (click a red bone in the joint map):").small().strong());
        for b in missing {
            let name = retarget_core::mapping::HUMANOID[b].name;
            let cost = retarget_core::retarget::missing_bone_cost(name);
            ui.add(egui::Label::new(egui::RichText::new(format!("{name}: {cost}")).small()).wrap());
        }
    }
}
