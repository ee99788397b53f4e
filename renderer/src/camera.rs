//! Orbit camera as pure maths: yaw/pitch/distance around a target, right-handed, Y-up,
//! projecting to wgpu clip space (x, y in -1..1 with y up, z in 0..1).

use glam::{Mat4, Vec2, Vec3, Vec4Swizzles as _};

/// A camera orbiting `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at, world space.
    pub target: Vec3,
    /// Distance from the target.
    pub distance: f32,
    /// Rotation about world +Y, radians (0 looks along -Z, i.e. from +Z toward the target).
    pub yaw: f32,
    /// Elevation, radians, clamped to just under ±90°.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self { target: Vec3::ZERO, distance: 3.0, yaw: 0.0, pitch: 0.0, fov_y: 40f32.to_radians() }
    }
}

/// Largest |pitch|, so the view never flips over the pole.
const MAX_PITCH: f32 = 1.55;

impl OrbitCamera {
    /// Eye position in world space.
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.clamp(-MAX_PITCH, MAX_PITCH).sin_cos();
        self.target + Vec3::new(sy * cp, sp, cy * cp) * self.distance
    }

    /// `view_from_world`.
    #[must_use]
    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// `clip_from_view` for a viewport aspect ratio (width / height).
    #[must_use]
    pub fn clip_from_view(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance * 100.0 + 1.0;
        glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far)
    }

    /// `clip_from_world`.
    #[must_use]
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        self.clip_from_view(aspect) * self.view_from_world()
    }

    /// Projects a world point to pixel coordinates (origin top-left) and depth 0..1, or `None`
    /// when it is behind the camera.
    #[must_use]
    pub fn project(&self, p: Vec3, viewport_px: Vec2) -> Option<(Vec2, f32)> {
        let c = self.clip_from_world(viewport_px.x / viewport_px.y) * p.extend(1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let ndc = c.xyz() / c.w;
        Some((Vec2::new((ndc.x + 1.0) * 0.5 * viewport_px.x, (1.0 - ndc.y) * 0.5 * viewport_px.y), ndc.z))
    }

    /// Orbits by a pointer drag in pixels (`sensitivity` radians per pixel).
    pub fn orbit(&mut self, drag_px: Vec2, sensitivity: f32) {
        self.yaw -= drag_px.x * sensitivity;
        self.pitch = (self.pitch + drag_px.y * sensitivity).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// The world offset that moves the view by a pointer drag of `drag_px` pixels in a viewport
    /// `viewport_height_px` tall (the point under the cursor follows it, at the target's depth).
    #[must_use]
    pub fn pan_offset(&self, drag_px: Vec2, viewport_height_px: f32) -> Vec3 {
        let forward = (self.target - self.eye()).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        let per_px = 2.0 * self.distance * (self.fov_y * 0.5).tan() / viewport_height_px.max(1.0);
        (-right * drag_px.x + up * drag_px.y) * per_px
    }

    /// Pans: moves the target (and the eye with it) by a pointer drag in pixels.
    pub fn pan(&mut self, drag_px: Vec2, viewport_height_px: f32) {
        let d = self.pan_offset(drag_px, viewport_height_px);
        if d.is_finite() {
            self.target += d;
        }
    }

    /// Zooms by a factor (> 1 moves away).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(1e-3, 1e6);
        }
    }

    /// Places the camera so the bounding sphere of `points` fills the view; keeps yaw and pitch.
    pub fn frame_all(&mut self, points: &[Vec3]) {
        let finite = points.iter().filter(|p| p.is_finite());
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in finite {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        if !lo.is_finite() {
            return;
        }
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        self.target = center;
        self.distance = radius / (self.fov_y * 0.5).sin() * 1.1;
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn pan_moves_the_point_under_the_cursor_with_it() {
        let mut cam = OrbitCamera { yaw: 0.3, pitch: 0.2, ..Default::default() };
        let vp = Vec2::new(800.0, 600.0);
        let before = cam.project(cam.target, vp).expect("visible").0;
        let dist = cam.distance;
        let target = cam.target;
        cam.pan(Vec2::new(40.0, -25.0), vp.y);
        // The old target now appears 40 px right and 25 px up of the centre... of where it was:
        // dragging moves the scene with the pointer.
        let after = cam.project(target, vp).expect("visible").0;
        assert!((after - before - Vec2::new(40.0, -25.0)).length() < 0.5, "{before} -> {after}");
        assert!((cam.distance - dist).abs() < 1e-6, "panning keeps the distance");
    }

    use super::*;

    #[test]
    fn target_projects_to_centre() {
        let cam = OrbitCamera { target: Vec3::new(1.0, 2.0, 3.0), yaw: 0.7, pitch: 0.3, ..Default::default() };
        let (px, depth) = cam.project(cam.target, Vec2::new(800.0, 600.0)).expect("in front");
        assert!(px.abs_diff_eq(Vec2::new(400.0, 300.0), 1e-3), "{px}");
        assert!((0.0..1.0).contains(&depth));
    }

    #[test]
    fn default_view_looks_from_plus_z_with_y_up() {
        let cam = OrbitCamera::default();
        assert!(cam.eye().abs_diff_eq(Vec3::new(0.0, 0.0, 3.0), 1e-5));
        let vp = Vec2::new(100.0, 100.0);
        let (right, _) = cam.project(Vec3::X * 0.5, vp).expect("visible");
        let (up, _) = cam.project(Vec3::Y * 0.5, vp).expect("visible");
        assert!(right.x > 50.0 && (right.y - 50.0).abs() < 1e-3, "+X is to the right: {right}");
        assert!(up.y < 50.0 && (up.x - 50.0).abs() < 1e-3, "+Y is up: {up}");
        assert!(cam.project(Vec3::new(0.0, 0.0, 10.0), vp).is_none(), "behind the eye");
    }

    #[test]
    fn frame_all_fits_points() {
        let mut cam = OrbitCamera::default();
        let pts = [Vec3::new(-0.5, 0.0, 0.0), Vec3::new(0.5, 1.8, 0.2)];
        cam.frame_all(&pts);
        let vp = Vec2::new(640.0, 480.0);
        for p in pts {
            let (px, _) = cam.project(p, vp).expect("visible");
            assert!(px.x > 0.0 && px.x < vp.x && px.y > 0.0 && px.y < vp.y, "{p} -> {px}");
        }
    }

    #[test]
    fn pitch_is_clamped() {
        let mut cam = OrbitCamera::default();
        cam.orbit(Vec2::new(0.0, 1e6), 0.01);
        assert!(cam.pitch <= MAX_PITCH);
        assert!(cam.view_from_world().is_finite());
    }
}
