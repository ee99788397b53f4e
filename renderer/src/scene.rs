//! CPU-side draw data: what to draw, in world space, with colours. Built per frame by the caller
//! from plain positions (the renderer knows nothing of skeletons or clips).

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec2, Vec3};

use crate::camera::OrbitCamera;

/// A thick line segment; width in pixels. Keep in sync with `struct Segment` in `lines.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SegmentGpu {
    /// Start, world space.
    pub a: [f32; 3],
    /// Width in pixels.
    pub width_px: f32,
    /// End, world space.
    pub b: [f32; 3],
    /// Padding to 16 bytes.
    pub pad: f32,
    /// RGBA colour (display values, 0..1).
    pub color: [f32; 4],
}

/// A round marker; radius in pixels. Keep in sync with `struct Disc` in `discs.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct DiscGpu {
    /// Centre, world space.
    pub center: [f32; 3],
    /// Radius in pixels.
    pub radius_px: f32,
    /// RGBA colour (display values, 0..1).
    pub color: [f32; 4],
}

/// Per-view uniforms. Keep in sync with `struct Globals` in the shaders.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GlobalsGpu {
    /// Projection times view.
    pub clip_from_world: [[f32; 4]; 4],
    /// Viewport size in pixels.
    pub viewport_px: [f32; 2],
    /// Padding to 16 bytes.
    pub pad: [f32; 2],
}

const _: () = assert!(std::mem::size_of::<SegmentGpu>() == 48);
const _: () = assert!(std::mem::size_of::<DiscGpu>() == 32);
const _: () = assert!(std::mem::size_of::<GlobalsGpu>() == 80);

/// Colours of a drawn skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct SkeletonStyle {
    /// Bone colour (each bone takes its child joint's colour when `joint_colors` is given).
    pub bone_color: [f32; 4],
    /// Per-joint marker colours; `None` uses `joint_color`.
    pub joint_colors: Option<Vec<[f32; 4]>>,
    /// Default joint colour.
    pub joint_color: [f32; 4],
    /// Bone width in pixels.
    pub bone_width_px: f32,
    /// Joint marker radius in pixels.
    pub joint_radius_px: f32,
}

impl Default for SkeletonStyle {
    fn default() -> Self {
        Self {
            bone_color: [0.47, 0.67, 0.9, 1.0],
            joint_colors: None,
            joint_color: [0.86, 0.88, 0.92, 1.0],
            bone_width_px: 4.0,
            joint_radius_px: 4.0,
        }
    }
}

/// Everything drawn in one view.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// Segments on the ground (grid, trajectories), drawn first; meshes cover them.
    pub ground: Vec<SegmentGpu>,
    /// Soft contact shadows on the ground (radius in world units), drawn over the ground.
    pub shadows: Vec<DiscGpu>,
    /// Skinned meshes, depth-tested.
    pub meshes: Vec<crate::mesh::MeshInstance>,
    /// Thick segments (bones), drawn over the meshes, in order.
    pub segments: Vec<SegmentGpu>,
    /// Round markers (joints, contacts), drawn over the segments.
    pub discs: Vec<DiscGpu>,
}

impl Scene {
    /// A ground grid on the plane y = `y`, centred at `center`, lines every `step`.
    pub fn add_grid(&mut self, center: Vec3, half_extent: f32, step: f32, y: f32, color: [f32; 4]) {
        if !(step > 0.0 && half_extent > 0.0 && step.is_finite() && half_extent.is_finite()) {
            return;
        }
        let n = (half_extent / step).floor().min(200.0) as i32;
        let (cx, cz) = ((center.x / step).round() * step, (center.z / step).round() * step);
        for i in -n..=n {
            let o = i as f32 * step;
            let width = if i == 0 { 1.5 } else { 1.0 };
            self.add_ground_segment(
                Vec3::new(cx + o, y, cz - half_extent),
                Vec3::new(cx + o, y, cz + half_extent),
                width,
                color,
            );
            self.add_ground_segment(
                Vec3::new(cx - half_extent, y, cz + o),
                Vec3::new(cx + half_extent, y, cz + o),
                width,
                color,
            );
        }
    }

    /// One segment.
    pub fn add_segment(&mut self, a: Vec3, b: Vec3, width_px: f32, color: [f32; 4]) {
        if a.is_finite() && b.is_finite() {
            self.segments.push(SegmentGpu { a: a.to_array(), width_px, b: b.to_array(), pad: 0.0, color });
        }
    }

    /// One segment on the ground layer (under meshes).
    pub fn add_ground_segment(&mut self, a: Vec3, b: Vec3, width_px: f32, color: [f32; 4]) {
        if a.is_finite() && b.is_finite() {
            self.ground.push(SegmentGpu { a: a.to_array(), width_px, b: b.to_array(), pad: 0.0, color });
        }
    }

    /// A polyline on the ground layer (a foot trajectory).
    pub fn add_polyline(&mut self, points: &[Vec3], width_px: f32, color: [f32; 4]) {
        for w in points.windows(2) {
            self.add_ground_segment(w[0], w[1], width_px, color);
        }
    }

    /// A soft round shadow lying on the ground plane at `center` (world radius `radius`), its
    /// colour's alpha at the centre fading to zero at the rim.
    pub fn add_shadow(&mut self, center: Vec3, radius: f32, color: [f32; 4]) {
        if center.is_finite() && radius.is_finite() && radius > 0.0 {
            self.shadows.push(DiscGpu { center: center.to_array(), radius_px: radius, color });
        }
    }

    /// A skinned mesh with this frame's world-from-bind matrices.
    pub fn add_mesh(&mut self, mesh: &std::sync::Arc<crate::mesh::GpuMesh>, skin: Vec<[f32; 16]>) {
        self.add_morphed_mesh(mesh, skin, &[]);
    }

    /// A skinned mesh with this frame's world-from-bind matrices and morph-target weights (one
    /// per target of the mesh; missing ones are zero, weights that are zero or not finite are
    /// left out).
    pub fn add_morphed_mesh(
        &mut self,
        mesh: &std::sync::Arc<crate::mesh::GpuMesh>,
        skin: Vec<[f32; 16]>,
        weights: &[f32],
    ) {
        let morphs = weights
            .iter()
            .enumerate()
            .take(mesh.target_count())
            .filter(|(_, w)| w.is_finite() && **w != 0.0)
            .map(|(t, w)| (t as u32, *w))
            .collect();
        self.meshes.push(crate::mesh::MeshInstance { mesh: std::sync::Arc::clone(mesh), skin, morphs });
    }

    /// One marker.
    pub fn add_disc(&mut self, center: Vec3, radius_px: f32, color: [f32; 4]) {
        if center.is_finite() {
            self.discs.push(DiscGpu { center: center.to_array(), radius_px, color });
        }
    }

    /// A skeleton from world joint positions and parent indices (`parents[i] < i` not required).
    pub fn add_skeleton(&mut self, positions: &[Vec3], parents: &[Option<usize>], style: &SkeletonStyle) {
        let color_of =
            |j: usize| style.joint_colors.as_ref().and_then(|c| c.get(j).copied()).unwrap_or(style.joint_color);
        for (j, p) in positions.iter().enumerate() {
            if let Some(Some(par)) = parents.get(j)
                && let Some(q) = positions.get(*par)
            {
                self.add_segment(*q, *p, style.bone_width_px, style.bone_color);
            }
        }
        for (j, p) in positions.iter().enumerate() {
            self.add_disc(*p, style.joint_radius_px, color_of(j));
        }
    }
}

/// A camera and the pixel rectangle it draws into.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// The camera.
    pub camera: OrbitCamera,
    /// Left, top, width, height in pixels of the output image.
    pub rect: [u32; 4],
}

impl View {
    /// Uniforms for this view.
    #[must_use]
    pub fn globals(&self) -> GlobalsGpu {
        let size = Vec2::new(self.rect[2].max(1) as f32, self.rect[3].max(1) as f32);
        let m: Mat4 = self.camera.clip_from_world(size.x / size.y);
        GlobalsGpu { clip_from_world: m.to_cols_array_2d(), viewport_px: size.to_array(), pad: [0.0; 2] }
    }

    /// Pixel position (in the whole image) of a world point, or `None` behind the camera.
    #[must_use]
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        let size = Vec2::new(self.rect[2] as f32, self.rect[3] as f32);
        self.camera.project(p, size).map(|(px, _)| px + Vec2::new(self.rect[0] as f32, self.rect[1] as f32))
    }
}

/// CPU picking: the joint whose projected position is nearest to `cursor` (pixels in the
/// image), within `radius_px`. Same camera maths as the GPU, so it agrees with what is drawn.
#[must_use]
pub fn pick(view: &View, positions: &[Vec3], cursor: Vec2, radius_px: f32) -> Option<usize> {
    positions
        .iter()
        .enumerate()
        .filter_map(|(j, p)| view.project(*p).map(|px| (j, px.distance(cursor))))
        .filter(|(_, d)| *d <= radius_px)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(j, _)| j)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skeleton_becomes_segments_and_discs() {
        let mut s = Scene::default();
        let p = [Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 2.0, 0.0)];
        s.add_skeleton(&p, &[None, Some(0), Some(1)], &SkeletonStyle::default());
        assert_eq!(s.segments.len(), 2);
        assert_eq!(s.discs.len(), 3);
        s.add_segment(Vec3::NAN, Vec3::ZERO, 1.0, [1.0; 4]);
        assert_eq!(s.segments.len(), 2, "non-finite input is dropped");
    }

    #[test]
    fn picking_finds_the_nearest_projected_joint() {
        let mut cam = OrbitCamera::default();
        let p = [Vec3::new(-0.5, 0.0, 0.0), Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.0, 0.8, 0.0)];
        cam.frame_all(&p);
        let view = View { camera: cam, rect: [0, 0, 400, 300] };
        for (j, q) in p.iter().enumerate() {
            let px = view.project(*q).unwrap();
            assert_eq!(pick(&view, &p, px + Vec2::new(2.0, -1.0), 8.0), Some(j));
        }
        assert_eq!(pick(&view, &p, Vec2::new(5.0, 5.0), 8.0), None);
    }
}
