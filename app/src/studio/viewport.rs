//! The viewport: the session's scenes as renderer draw data (poses, overlays, colours), the
//! orbit camera's input, joint picking and object dragging, and drawing with wgpu into a texture
//! (or with egui's painter where there is no device).

use egui::{Color32, Pos2, Stroke, Vec2};
use glam::Vec3;
use retarget_core::{
    Transform,
    mapping::{AMBIGUOUS, HUMANOID},
};
use retarget_renderer::{RenderContext, Scene, SkeletonStyle, View};

use super::{Command, Document, Slot, StudioApp};
use crate::render::world_positions;

/// One view of the viewport: the slot, its scene, camera, world joint positions and local pose.
/// No face shapes.
static NO_MORPHS: retarget_core::io::gltf::MorphWeights = retarget_core::io::gltf::MorphWeights { meshes: Vec::new() };

type SlotScene = (Slot, Scene, View, Vec<Vec3>, Vec<Transform>);

/// The viewport texture and the renderer drawing into it.
pub(super) struct GpuView {
    ctx: RenderContext,
    /// Uploaded skinned meshes per document id.
    meshes: Vec<(u64, Vec<crate::render::UploadedMesh>)>,
    target: Option<(wgpu::Texture, wgpu::TextureView, egui::TextureId, [u32; 2])>,
    /// Times the viewport's GPU work, where the device has timestamp queries.
    timer: Option<retarget_renderer::GpuTimer>,
}

const COL_JOINT: [f32; 4] = [0.86, 0.88, 0.92, 1.0];
/// A mapped joint (and bone, in the body view).
pub(super) const COL_MAPPED: [f32; 4] = [0.45, 0.75, 1.0, 1.0];
const COL_AMBIGUOUS: [f32; 4] = [1.0, 0.6, 0.2, 1.0];
/// The selected joint (and the bone being edited, in the body view).
pub(super) const COL_SELECTED: [f32; 4] = [1.0, 0.85, 0.25, 1.0];
const COL_PATH: [f32; 4] = [0.35, 0.85, 0.5, 1.0];
const COL_RAW_PATH: [f32; 4] = [0.95, 0.45, 0.35, 1.0];
const COL_SOURCE_PATH: [f32; 4] = [0.62, 0.62, 0.68, 1.0];
const COL_CONTACT: [f32; 4] = [0.85, 0.5, 1.0, 1.0];
const COL_TARGET: [f32; 4] = [1.0, 0.3, 0.55, 1.0];
const COL_GRID: [f32; 4] = [0.27, 0.28, 0.31, 1.0];
const BACKGROUND: [f32; 4] = [0.149, 0.157, 0.18, 1.0];

impl StudioApp {
    /// The scene object drawn within 12 points of `pos` in the target's view, if any.
    fn object_under(&self, pos: Pos2) -> Option<usize> {
        let (_, view, _, rect, ppp) = self.last_views.iter().find(|v| v.0 == Slot::Target)?;
        self.session
            .objects
            .iter()
            .enumerate()
            .filter_map(|(i, (_, p))| {
                let q = view.project(*p)?;
                let at = Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp);
                Some((i, at.distance(pos)))
            })
            .filter(|(_, d)| *d < 12.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Where a scene object was drawn last frame, in egui points.
    #[must_use]
    pub fn object_screen_pos(&self, i: usize) -> Option<Pos2> {
        let (_, view, _, rect, ppp) = self.last_views.iter().find(|v| v.0 == Slot::Target)?;
        let q = view.project(self.session.objects.get(i)?.1)?;
        Some(Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp))
    }

    /// Where a joint was drawn last frame, in egui points (for tests and tools that click it).
    #[must_use]
    pub fn joint_screen_pos(&self, slot: Slot, joint: usize) -> Option<egui::Pos2> {
        let (_, view, p, rect, ppp) = self.last_views.iter().find(|v| v.0 == slot)?;
        let q = view.project(*p.get(joint)?)?;
        Some(Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp))
    }

    /// Where a world (Y-up metres) point lands in a slot's view as drawn last frame, in egui
    /// points; `None` behind the camera or for a slot not drawn.
    #[must_use]
    pub fn world_screen_pos(&self, slot: Slot, p: Vec3) -> Option<egui::Pos2> {
        let (_, view, _, rect, ppp) = self.last_views.iter().find(|v| v.0 == slot)?;
        let q = view.project(p)?;
        Some(Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp))
    }

    /// The part of the viewport a slot's view took last frame, in egui points.
    #[must_use]
    pub fn slot_rect(&self, slot: Slot) -> Option<egui::Rect> {
        let (_, view, _, rect, ppp) = self.last_views.iter().find(|v| v.0 == slot)?;
        let [x, y, w, h] = view.rect.map(|v| v as f32 / ppp);
        Some(egui::Rect::from_min_size(rect.min + egui::vec2(x, y), egui::vec2(w, h)))
    }

    /// The scenes (one per filled slot) at the current time, with views fitted into `rect`.
    fn scenes(&self, rect: egui::Rect, ppp: f32) -> Vec<SlotScene> {
        let mut slots: Vec<Slot> = Vec::new();
        if self.session.source.is_some() {
            slots.push(Slot::Source);
        }
        if self.session.target.is_some() {
            slots.push(Slot::Target);
        }
        let n = slots.len().max(1) as f32;
        let (w, h) = ((rect.width() * ppp) as u32, (rect.height() * ppp) as u32);
        let mut out = Vec::new();
        for (i, slot) in slots.into_iter().enumerate() {
            let Some(doc) = self.session.doc(slot) else { continue };
            let im = &doc.imported;
            let trial = self.session.shown_trial.and_then(|i| self.session.behavior_tests.as_ref()?.get(i));
            let performing = self.session.performance.as_ref().filter(|p| !p.poses.is_empty());
            let pose: Vec<Transform> = match (slot, &self.session.preview) {
                (Slot::Target, _) if trial.is_some() => trial.map(|t| t.pose.clone()).unwrap_or_default(),
                (Slot::Target, _) if performing.is_some() => performing
                    .map(|p| {
                        let f = ((self.session.time / p.period).round() as usize).min(p.poses.len() - 1);
                        p.poses[f].clone()
                    })
                    .unwrap_or_default(),
                (Slot::Target, Some(p)) if !p.poses.is_empty() => {
                    let f = ((self.session.time / p.period).round() as usize).min(p.poses.len() - 1);
                    p.poses[f].clone()
                }
                _ => {
                    let mut l = im.skeleton.rest_local().to_vec();
                    if let (Slot::Source, Some(c)) = (slot, self.session.current_clip()) {
                        c.sample(&im.skeleton, self.session.time.min(c.duration()), &mut l);
                    }
                    l
                }
            };
            let p = world_positions(im, &pose);
            let colors = joint_colors(doc, slot, self.session.selected, p.len());
            let floor = p.iter().map(|x| x.y).fold(f32::INFINITY, f32::min);
            let center = p.iter().copied().sum::<Vec3>() / p.len().max(1) as f32;
            let mut scene = Scene::default();
            scene.add_grid(Vec3::new(center.x, floor, center.z), 2.0, 0.25, floor, COL_GRID);
            if let Some(prev) = self.session.preview.as_ref().filter(|_| trial.is_none() && performing.is_none()) {
                // Contact markers about every 0.1 s of a plant.
                let every = ((0.1 / prev.period.max(1e-4)).round() as usize).max(1);
                let (source, marked) = match slot {
                    Slot::Source => (&prev.source_paths, &prev.source_paths),
                    Slot::Target => (&prev.scaled_source_paths, &prev.foot_paths),
                };
                if self.show_source_paths {
                    for path in source {
                        scene.add_polyline(path, 1.5, COL_SOURCE_PATH);
                    }
                }
                if slot == Slot::Target {
                    if self.show_raw_paths {
                        for path in &prev.raw_foot_paths {
                            scene.add_polyline(path, 1.5, COL_RAW_PATH);
                        }
                    }
                    for path in &prev.foot_paths {
                        scene.add_polyline(path, 2.0, COL_PATH);
                    }
                }
                if self.show_contacts {
                    for (path, planted) in marked.iter().zip(&prev.contacts) {
                        for (f, q) in path.iter().enumerate().step_by(every) {
                            if planted.get(f).copied().unwrap_or(false) {
                                scene.add_disc(*q, 2.5, COL_CONTACT);
                            }
                        }
                    }
                }
            }
            if slot == Slot::Target {
                // Behavior targets: the shown test's, or the performance's scene objects.
                if let Some(t) = trial.and_then(|t| t.target) {
                    scene.add_disc(t, 7.0, COL_TARGET);
                }
                if performing.is_some() {
                    for (_, q) in &self.session.objects {
                        scene.add_disc(*q, 6.0, COL_TARGET);
                    }
                }
            }
            crate::render::add_foot_shadows(&mut scene, &p, &doc.map, floor);
            if self.show_skeleton || !self.show_mesh || im.meshes.is_empty() {
                let style = SkeletonStyle { joint_colors: Some(colors), ..Default::default() };
                scene.add_skeleton(&p, im.skeleton.parents(), &style);
            } else if let Some((_, j)) = self.session.selected.filter(|(s, _)| *s == slot)
                && let Some(q) = p.get(j)
            {
                scene.add_disc(*q, 5.0, COL_SELECTED);
            }
            // The view fits what is drawn: the whole mesh where it shows, else the skeleton.
            let mut camera = self.camera;
            let mut framed = p.clone();
            if self.show_mesh {
                doc.mesh_boxes.add_corners(im, &pose, &mut framed);
            }
            camera.frame_all(&framed);
            camera.distance *= self.zoom;
            camera.target += self.pan;
            let x0 = (w as f32 * i as f32 / n) as u32;
            let x1 = (w as f32 * (i + 1) as f32 / n) as u32;
            let view = View { camera, rect: [x0, 0, x1 - x0, h.max(1)] };
            out.push((slot, scene, view, p, pose));
        }
        out
    }

    /// The central viewport: camera input, picking, the scenes drawn (wgpu, else the painter)
    /// and the labels over them.
    pub(super) fn viewport(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame, cmds: &mut Vec<Command>) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        let ppp_now = ui.ctx().pixels_per_point();
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, color32(BACKGROUND));
        if self.session.source.is_none() && self.session.target.is_none() {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Open or drop a motion and a character",
                egui::FontId::proportional(18.0),
                Color32::from_gray(170),
            );
            return;
        }
        self.camera_input(ui, &response, ppp_now, cmds);
        let ppp = ui.ctx().pixels_per_point();
        let mut scenes = self.scenes(rect, ppp);
        self.last_views = scenes.iter().map(|(slot, _, view, p, _)| (*slot, *view, p.clone(), rect, ppp)).collect();
        // Click: pick the joint under the cursor in the view it lands in.
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let px = glam::Vec2::new((pos.x - rect.left()) * ppp, (pos.y - rect.top()) * ppp);
            let hit = scenes.iter().find_map(|(slot, _, view, p, _)| {
                let [x, _, w, _] = view.rect;
                (px.x >= x as f32 && px.x < (x + w) as f32)
                    .then(|| retarget_renderer::pick(view, p, px, 8.0 * ppp).map(|j| (*slot, j)))
                    .flatten()
            });
            match (self.session.pick_mode, self.session.selected_bone, hit) {
                (true, Some((bslot, bone)), Some((slot, j))) if bslot == slot => {
                    cmds.push(Command::Assign { slot, bone, joint: Some(j) });
                }
                _ => cmds.push(Command::Select(hit)),
            }
        }
        let drawn = self.draw_gpu(frame, &mut scenes, rect, ppp, &painter);
        self.gpu_frames += u64::from(drawn);
        if !drawn {
            draw_with_painter(&painter, rect, ppp, &scenes);
        }
        self.view_labels(&painter, rect, ppp, &scenes);
    }

    /// Camera input: drag orbits, right- or shift-drag pans, scroll zooms (both views
    /// together), F frames the characters again. Dragging a scene object (while a script
    /// performs) moves it in the view's plane; the script performs again when it is let go.
    fn camera_input(&mut self, ui: &egui::Ui, response: &egui::Response, ppp_now: f32, cmds: &mut Vec<Command>) {
        if response.drag_started_by(egui::PointerButton::Primary)
            && self.session.performance.is_some()
            && let Some(pos) = response.interact_pointer_pos()
        {
            self.dragging_object = self.object_under(pos);
        }
        if let Some(i) = self.dragging_object {
            if response.dragged() {
                let d = response.drag_delta();
                if let (Some((_, view, _, _, ppp)), Some((_, p))) =
                    (self.last_views.iter().find(|v| v.0 == Slot::Target), self.session.objects.get(i))
                {
                    let cam = view.camera;
                    let along = (*p - cam.eye()).dot((cam.target - cam.eye()).normalize_or_zero());
                    let scale = along / cam.distance.max(1e-6);
                    let offset = -cam.pan_offset(glam::Vec2::new(d.x, d.y) * *ppp, view.rect[3] as f32) * scale;
                    cmds.push(Command::MoveObject(i, *p + offset));
                }
            }
            if response.drag_stopped() {
                self.dragging_object = None;
                cmds.push(Command::Reperform);
            }
        } else if response.dragged() {
            let d = response.drag_delta();
            let shift = ui.input(|i| i.modifiers.shift);
            if response.dragged_by(egui::PointerButton::Secondary)
                || response.dragged_by(egui::PointerButton::Middle)
                || shift
            {
                if let Some((_, view, ..)) = self.last_views.first() {
                    self.pan += view.camera.pan_offset(glam::Vec2::new(d.x, d.y) * ppp_now, view.rect[3] as f32);
                }
            } else {
                self.camera.orbit(glam::Vec2::new(d.x, d.y), 0.01);
            }
        }
        if response.hovered() && ui.input(|i| i.key_pressed(egui::Key::F)) && ui.memory(|m| m.focused().is_none()) {
            self.pan = Vec3::ZERO;
            self.zoom = 1.35;
        }
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if response.hovered() && scroll != 0.0 {
            self.zoom = (self.zoom * (-scroll * 0.002).exp()).clamp(0.2, 5.0);
        }
    }

    /// The names over the views: scene objects' while a script performs, each view's title
    /// (and what to click in pick mode), and the selected joint's.
    fn view_labels(&self, painter: &egui::Painter, rect: egui::Rect, ppp: f32, scenes: &[SlotScene]) {
        // Scene objects' names while a script performs.
        if self.session.performance.is_some() {
            for i in 0..self.session.objects.len() {
                if let Some(at) = self.object_screen_pos(i) {
                    painter.text(
                        at + Vec2::new(8.0, -8.0),
                        egui::Align2::LEFT_BOTTOM,
                        &self.session.objects[i].0,
                        egui::FontId::proportional(12.0),
                        color32(COL_TARGET),
                    );
                }
            }
        }
        // Labels over the views.
        for (slot, _, view, p, _) in scenes {
            let x = rect.left() + view.rect[0] as f32 / ppp + 10.0;
            let mut title = slot.label().to_string();
            if let (true, Some((bs, bone))) = (self.session.pick_mode, self.session.selected_bone)
                && bs == *slot
            {
                title = format!("{title} — click the joint for {}", HUMANOID[bone].name);
            }
            painter.text(
                Pos2::new(x, rect.top() + 8.0),
                egui::Align2::LEFT_TOP,
                title,
                egui::FontId::proportional(14.0),
                Color32::from_gray(200),
            );
            if let Some((s, j)) = self.session.selected
                && s == *slot
                && let (Some(q), Some(doc)) = (p.get(j).and_then(|q| view.project(*q)), self.session.doc(s))
            {
                let at = Pos2::new(rect.left() + q.x / ppp + 8.0, rect.top() + q.y / ppp - 8.0);
                painter.text(
                    at,
                    egui::Align2::LEFT_BOTTOM,
                    doc.imported.skeleton.name(j),
                    egui::FontId::proportional(13.0),
                    Color32::WHITE,
                );
            }
        }
    }

    /// Renders the scenes with wgpu into a texture shown in `rect`, their meshes added to them.
    /// False without a device.
    fn draw_gpu(
        &mut self,
        frame: &eframe::Frame,
        scenes: &mut [SlotScene],
        rect: egui::Rect,
        ppp: f32,
        painter: &egui::Painter,
    ) -> bool {
        let Some(rs) = frame.wgpu_render_state() else { return false };
        let gpu = self.gpu.get_or_insert_with(|| GpuView {
            ctx: RenderContext::with_samples(
                rs.device.clone(),
                rs.queue.clone(),
                format!("{:?}", rs.adapter.get_info().backend),
                // 4x MSAA on graphics hardware; a software rasteriser (lavapipe) draws single-sampled
                // to stay interactive (`cargo bench -p retarget-renderer`).
                if retarget_renderer::context::msaa_supported(&rs.adapter)
                    && rs.adapter.get_info().device_type != wgpu::DeviceType::Cpu
                {
                    4
                } else {
                    1
                },
            ),
            target: None,
            meshes: Vec::new(),
            timer: retarget_renderer::GpuTimer::new(&rs.device, &rs.queue),
        });
        if let Some(ms) = gpu.timer.as_mut().and_then(|t| t.poll(&rs.device)) {
            self.gpu_ms = Some(self.gpu_ms.map_or(ms, |g| g + (ms - g) / 30.0));
        }
        let size = [((rect.width() * ppp) as u32).max(1), ((rect.height() * ppp) as u32).max(1)];
        if gpu.target.as_ref().is_none_or(|t| t.3 != size) {
            let texture = rs.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("studio_viewport"),
                size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: retarget_renderer::FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let mut renderer = rs.renderer.write();
            let id = match gpu.target.take() {
                Some((_, _, id, _)) => {
                    renderer.update_egui_texture_from_wgpu_texture(&rs.device, &view, wgpu::FilterMode::Linear, id);
                    id
                }
                None => renderer.register_native_texture(&rs.device, &view, wgpu::FilterMode::Linear),
            };
            gpu.target = Some((texture, view, id, size));
        }
        // Meshes: uploaded once per document, posed every frame.
        gpu.meshes.retain(|(id, _)| {
            [&self.session.source, &self.session.target].iter().any(|d| d.as_ref().is_some_and(|d| d.id == *id))
        });
        for (slot, scene, _, _, pose) in scenes.iter_mut() {
            if self.show_mesh
                && let Some(doc) = self.session.doc(*slot)
            {
                if !gpu.meshes.iter().any(|(id, _)| *id == doc.id) {
                    let up = crate::render::upload(&gpu.ctx, &doc.imported);
                    gpu.meshes.push((doc.id, up));
                }
                if let Some((_, up)) = gpu.meshes.iter().find(|(id, _)| *id == doc.id) {
                    // A performance's face moves with its body.
                    let face = match (slot, &self.session.performance) {
                        (Slot::Target, Some(p)) if self.session.shown_trial.is_none() => {
                            (&p.morphs, (self.session.time / p.period).round() as usize)
                        }
                        _ => (&NO_MORPHS, 0),
                    };
                    crate::render::add_faced_meshes(scene, &doc.imported, pose, up, face);
                }
            }
        }
        let list: Vec<(&Scene, View)> = scenes.iter().map(|(_, s, v, _, _)| (s, *v)).collect();
        let Some((_, view, id, _)) = &gpu.target else { return false };

        let mut encoder =
            rs.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("studio_viewport") });
        if let Some(t) = &mut gpu.timer {
            t.begin(&mut encoder);
        }
        gpu.ctx.draw(&mut encoder, view, size, &list, Some(BACKGROUND));
        if let Some(t) = &mut gpu.timer {
            t.end(&mut encoder);
        }
        rs.queue.submit(std::iter::once(encoder.finish()));
        if let Some(t) = &mut gpu.timer {
            t.submitted();
        }
        painter.image(*id, rect, egui::Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)), Color32::WHITE);
        true
    }
}

/// An RGBA colour in 0..=1 as egui's 8-bit colour.
pub(super) fn color32(c: [f32; 4]) -> Color32 {
    let b = c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8);
    Color32::from_rgba_unmultiplied(b[0], b[1], b[2], b[3])
}

/// Each joint's colour in a slot's view: selected, mapped (by hand or with confidence),
/// ambiguous, or not mapped.
fn joint_colors(doc: &Document, slot: Slot, selected: Option<(Slot, usize)>, n: usize) -> Vec<[f32; 4]> {
    (0..n)
        .map(|j| {
            if selected == Some((slot, j)) {
                return COL_SELECTED;
            }
            match doc.map.joints.iter().position(|&x| x == Some(j)) {
                Some(b) if doc.map.locked[b] => COL_MAPPED,
                Some(b) if doc.report.bones.iter().any(|g| g.bone == b && g.confidence < AMBIGUOUS) => COL_AMBIGUOUS,
                Some(_) => COL_MAPPED,
                None => COL_JOINT,
            }
        })
        .collect()
}

/// The same scenes drawn with egui's painter (no wgpu device: UI tests, software fallbacks).
fn draw_with_painter(painter: &egui::Painter, rect: egui::Rect, ppp: f32, scenes: &[SlotScene]) {
    let to_screen =
        |v: &View, p: Vec3| v.project(p).map(|q| Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp));
    for (_, scene, view, _, _) in scenes {
        let clip = egui::Rect::from_min_size(
            Pos2::new(rect.left() + view.rect[0] as f32 / ppp, rect.top()),
            Vec2::new(view.rect[2] as f32 / ppp, rect.height()),
        );
        let p = painter.with_clip_rect(clip);
        for s in scene.ground.iter().chain(&scene.segments) {
            if let (Some(a), Some(b)) = (to_screen(view, Vec3::from(s.a)), to_screen(view, Vec3::from(s.b))) {
                p.line_segment([a, b], Stroke::new(s.width_px / ppp, color32(s.color)));
            }
        }
        for d in &scene.discs {
            if let Some(c) = to_screen(view, Vec3::from(d.center)) {
                p.circle_filled(c, d.radius_px / ppp, color32(d.color));
            }
        }
    }
}
