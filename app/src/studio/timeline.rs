//! The timeline: clip choice, mesh and skeleton toggles, play, step, the time slider, loop and
//! speed.

use super::{Command, StudioApp};

impl StudioApp {
    /// The timeline: clip choice, mesh and skeleton toggles, play, step, the time slider, loop
    /// and speed.
    pub(super) fn timeline(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        let duration = self.session.duration();
        ui.horizontal(|ui| {
            if let Some(src) = &self.session.source
                && src.imported.clips.len() > 1
            {
                let current = src.imported.clips.get(self.session.clip).map_or("", |c| c.name());
                egui::ComboBox::from_id_salt("clip_choice")
                    .selected_text(format!("Clip: {current}"))
                    .height(480.0)
                    .show_ui(ui, |ui| {
                        for (i, c) in src.imported.clips.iter().enumerate() {
                            if ui.selectable_label(i == self.session.clip, c.name()).clicked() {
                                cmds.push(Command::SelectClip(i));
                            }
                        }
                    })
                    .response
                    .widget_info(|| egui::WidgetInfo::labeled(egui::Role::ComboBox, true, "Clip"));
                ui.separator();
            }
            ui.checkbox(&mut self.show_mesh, "Mesh").on_hover_text("Draw skinned meshes");
            ui.checkbox(&mut self.show_skeleton, "Skeleton")
                .on_hover_text("Draw the skeleton over the mesh (always drawn for characters without one)");
            let label = if self.session.playing { "Pause" } else { "Play" };
            if ui.add_enabled(duration > 0.0, egui::Button::new(label)).clicked() {
                cmds.push(Command::SetPlaying(!self.session.playing));
            }
            if ui.add_enabled(duration > 0.0, egui::Button::new("<")).on_hover_text("Previous frame (Left)").clicked() {
                cmds.push(Command::Step(-1));
            }
            if ui.add_enabled(duration > 0.0, egui::Button::new(">")).on_hover_text("Next frame (Right)").clicked() {
                cmds.push(Command::Step(1));
            }
            let mut t = self.session.time;
            ui.spacing_mut().slider_width = (ui.available_width() - 200.0).max(120.0);
            let slider = egui::Slider::new(&mut t, 0.0..=duration.max(1e-3)).text("s").max_decimals(2);
            if ui.add_enabled(duration > 0.0, slider).changed() {
                cmds.push(Command::SetTime(t));
            }
            let mut looping = !self.session.no_loop;
            if ui.checkbox(&mut looping, "Loop").changed() {
                cmds.push(Command::SetLoop(looping));
            }
            let mut speed = if self.session.speed > 0.0 { self.session.speed } else { 1.0 };
            egui::ComboBox::from_id_salt("speed")
                .selected_text(format!("{speed}x"))
                .width(60.0)
                .show_ui(ui, |ui| {
                    for v in [0.25f32, 0.5, 1.0, 1.5, 2.0] {
                        if ui.selectable_value(&mut speed, v, format!("{v}x")).clicked() {
                            cmds.push(Command::SetSpeed(v));
                        }
                    }
                })
                .response
                .widget_info(|| egui::WidgetInfo::labeled(egui::Role::ComboBox, true, "Playback speed"));
        });
    }
}
