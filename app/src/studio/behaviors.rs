//! The behaviors window: the behavior tests on the target and the BML script box.

use egui::Color32;

use super::{Command, StudioApp};

impl StudioApp {
    /// Behavior tests on the target (each measure against its bar; a row shows its pose) and
    /// the BML box (perform a typed script live).
    pub(super) fn behaviors_window(&mut self, ctx: &egui::Context, cmds: &mut Vec<Command>) {
        let mut open = self.show_behaviors;
        // Over the source's half of the view: the target, which the behaviors act on, stays in sight.
        let left = self.last_views.first().map_or(400.0, |v| v.3.left() + 10.0);
        egui::Window::new("Behaviors")
            .open(&mut open)
            .default_width(420.0)
            .default_pos([left, 40.0])
            .constrain(true)
            .show(ctx, |ui| {
            ui.horizontal(|ui| {
                if ui.button("Run behavior tests").on_hover_text("Gaze, nod, shake and reaches on the target").clicked()
                {
                    cmds.push(Command::RunBehaviorTests);
                }
                if self.session.shown_trial.is_some() && ui.button("Back to the clip").clicked() {
                    cmds.push(Command::ShowTrial(None));
                }
            });
            if let Some(trials) = &self.session.behavior_tests {
                egui::ScrollArea::vertical().id_salt("tests_scroll").max_height(220.0).show(ui, |ui| {
                egui::Grid::new("behavior_tests").num_columns(4).striped(true).show(ui, |ui| {
                    for h in ["Test", "Measure", "Bar", "Result"] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    for (i, t) in trials.iter().enumerate() {
                        let r = &t.result;
                        let shown = self.session.shown_trial == Some(i);
                        if ui.selectable_label(shown, &r.name).on_hover_text("Show this test's pose").clicked() {
                            cmds.push(Command::ShowTrial(if shown { None } else { Some(i) }));
                        }
                        ui.label(format!("{:.*} {}", crate::behaviors::measure_decimals(r.unit), r.value, r.unit));
                        ui.label(&r.bar);
                        if r.pass {
                            ui.colored_label(Color32::from_rgb(110, 210, 130), "pass");
                        } else {
                            ui.colored_label(Color32::from_rgb(255, 110, 100), "FAIL");
                        }
                        ui.end_row();
                    }
                });
                });
            }
            ui.separator();
            ui.strong("BML script");
            ui.label(
                egui::RichText::new(
                    "gaze, head (NOD/SHAKE/TILT), animation (a source clip), reach, pointing, locomotion; targets \"x y z\" or visitor, cup, ball, door",
                )
                .small(),
            );
            ui.add(
                egui::TextEdit::multiline(&mut self.bml_text)
                    .code_editor()
                    .desired_rows(6)
                    .desired_width(f32::INFINITY),
            );
            ui.horizontal(|ui| {
                if ui.button("Perform").clicked() {
                    cmds.push(Command::Perform(self.bml_text.clone()));
                }
                if self.session.performance.is_some() && ui.button("Stop").clicked() {
                    cmds.push(Command::StopPerformance);
                }
                if self.session.performance.as_ref().is_some_and(|p| p.voice.is_some()) {
                    ui.checkbox(&mut self.voice.muted, "Mute").on_hover_text("Play the performance silently");
                    if let Some(why) = &self.voice.unavailable {
                        ui.label(egui::RichText::new("no sound").weak()).on_hover_text(format!(
                            "The voice cannot be played here: {why}."
                        ));
                    }
                }
            });
            if let Some(p) = &self.session.performance {
                egui::ScrollArea::vertical().id_salt("schedule_scroll").max_height(90.0).show(ui, |ui| {
                egui::Grid::new("bml_schedule").num_columns(3).show(ui, |ui| {
                    for t in &p.schedule {
                        ui.label(&t.id);
                        ui.label(format!("{:.2} s", t.times[0]));
                        ui.label(format!("to {:.2} s", t.times[4]));
                        ui.end_row();
                    }
                });
                });
            }
        });
        self.show_behaviors = open;
    }
}
