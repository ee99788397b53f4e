//! The insight panel: retarget options, overlay toggles, the quality metrics and the foot plots.

use egui::Color32;
use glam::Vec3;
use retarget_core::retarget::RootScale;

use super::{Command, Session, StudioApp};

impl StudioApp {
    /// Retarget options, overlay toggles, the metrics, and the foot plot (height and horizontal
    /// speed over the clip, with and without foot plants, the current time marked).
    pub(super) fn insight(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| self.options_column(ui, cmds));
            ui.separator();
            ui.vertical(|ui| metrics_column(ui, &self.session));
            ui.separator();
            self.foot_plots(ui);
        });
    }

    /// Retarget options (root scale, foot plants) and the overlay toggles.
    fn options_column(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        ui.set_width(190.0);
        ui.strong("Retarget");
        let mut o = self.session.options;
        egui::ComboBox::from_id_salt("root_scale")
            .selected_text(match o.root_scale {
                RootScale::HipHeight => "Root scale: hip height",
                RootScale::LegLength => "Root scale: leg length",
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut o.root_scale, RootScale::HipHeight, "Hip height")
                    .on_hover_text("Ratio of rest hip heights above the floor");
                ui.selectable_value(&mut o.root_scale, RootScale::LegLength, "Leg length")
                    .on_hover_text("Ratio of thigh + shin lengths");
            })
            .response
            .widget_info(|| egui::WidgetInfo::labeled(egui::Role::ComboBox, true, "Root scale"));
        ui.checkbox(&mut o.foot_plant, "Foot plants").on_hover_text("Pin planted feet and solve leg IK");
        if o != self.session.options {
            cmds.push(Command::SetOptions(o));
        }
        ui.checkbox(&mut self.show_source_paths, "Source foot paths")
            .on_hover_text("Grey: the source's feet; in the target's view scaled onto its floor");
        ui.checkbox(&mut self.show_raw_paths, "Paths without foot plants")
            .on_hover_text("Red: the target's feet before foot-plant enforcement");
        ui.checkbox(&mut self.show_contacts, "Contacts")
            .on_hover_text("Violet marks: frames where the source's feet are planted");
        ui.checkbox(&mut self.show_plot, "Foot plot");
    }

    /// The foot plots: height and horizontal speed over the clip, with and without foot plants,
    /// the current time marked.
    fn foot_plots(&self, ui: &mut egui::Ui) {
        let Some(p) = self.session.preview.as_ref().filter(|_| self.show_plot) else {
            ui.label("Open a source and a target to see the foot plot.");
            return;
        };
        let dt = f64::from(p.period.max(1e-6));
        let floor = p.foot_paths.iter().chain(&p.raw_foot_paths).flatten().map(|q| q.y).fold(f32::INFINITY, f32::min);
        let height = |path: &[Vec3]| -> Vec<[f64; 2]> {
            path.iter().enumerate().map(|(f, q)| [f as f64 * dt, f64::from(q.y - floor)]).collect()
        };
        let speed = |path: &[Vec3]| -> Vec<[f64; 2]> {
            path.windows(2)
                .enumerate()
                .map(|(f, w)| {
                    let d = w[1] - w[0];
                    [(f + 1) as f64 * dt, f64::from(Vec3::new(d.x, 0.0, d.z).length()) / dt]
                })
                .collect()
        };
        let now = f64::from(self.session.time);
        let w = ((ui.available_width() - 12.0) / 2.0).max(120.0);
        let h = ui.available_height().max(80.0);
        let names = ["left", "right"];
        let colors = [Color32::from_rgb(90, 200, 120), Color32::from_rgb(90, 160, 230)];
        for (title, f) in
            [("Foot height (m)", &height as &dyn Fn(&[Vec3]) -> Vec<[f64; 2]>), ("Foot speed (m/s)", &speed)]
        {
            let plot = egui_plot::Plot::new(title).width(w).height(h);
            // One legend for both plots (they draw the same series).
            let plot = match title.starts_with("Foot height") {
                true => {
                    plot.legend(egui_plot::Legend::default().text_style(egui::TextStyle::Small).background_alpha(0.6))
                }
                false => plot,
            };
            plot.y_axis_label(title).allow_scroll(false).show(ui, |plot| {
                for (k, path) in p.foot_paths.iter().enumerate() {
                    let c = colors[k % 2];
                    plot.line(egui_plot::Line::new(format!("{} final", names[k % 2]), f(path)).color(c));
                    if let Some(raw) = p.raw_foot_paths.get(k) {
                        plot.line(
                            egui_plot::Line::new(format!("{} no plants", names[k % 2]), f(raw))
                                .color(c.gamma_multiply(0.6))
                                .style(egui_plot::LineStyle::dashed_loose()),
                        );
                    }
                }
                plot.vline(egui_plot::VLine::new("now", now).color(Color32::from_rgb(255, 215, 80)));
            });
        }
    }
}

/// The quality metrics of the preview, with what each measures on hover.
fn metrics_column(ui: &mut egui::Ui, session: &Session) {
    ui.set_width(170.0);
    ui.strong("Metrics");
    if let Some(p) = &session.preview {
        let m = &p.metrics;
        egui::Grid::new("metrics").num_columns(2).show(ui, |ui| {
            let off = p.raw_metrics.map_or(String::new(), |r| format!(" (off {:.3})", r.foot_slide));
            let rows = [
                (
                    "Foot slide",
                    format!("{:.3}{off}", m.foot_slide),
                    "The target's planted feet, leg lengths per second (off: without foot plants)",
                ),
                ("Source slide", format!("{:.3}", m.source_foot_slide), "The source's, for comparison"),
                (
                    "Arm error",
                    format!("{:.1}°", m.arm_direction_error_deg),
                    "Mean angle between source and target arm bone directions",
                ),
                ("Below floor", format!("{:.1}%", m.below_floor * 100.0), "Frames with a foot joint under the floor"),
                ("Jerk ratio", format!("{:.2}", m.jerk_ratio), "Target joint jerk over the source's (1 = as smooth)"),
                (
                    "Contact F1",
                    format!("{:.2}", m.contact_f1),
                    "Agreement of the target's foot contacts with the source's (1 = all)",
                ),
            ];
            for (k, v, hint) in rows {
                ui.label(k).on_hover_text(hint);
                ui.label(v);
                ui.end_row();
            }
        });
    }
}
