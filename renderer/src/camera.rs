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
