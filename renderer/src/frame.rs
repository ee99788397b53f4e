//! What a draw keeps for the next: the depth (and multisampled colour) attachments, and per view
//! its uniform buffer and bind group, its instance buffers and, per mesh it draws, the skinning,
//! uniform and active-morph buffers with their bind group. A frame like the last one writes new
//! contents into them (`Queue::write_buffer`) and creates nothing; a buffer is replaced only
//! when a frame needs more room than it has (it then grows to the next power of two), a mesh's
//! bind group only when another mesh takes its place. As re_renderer does with its frame-global
//! resources, this trades a little memory for a draw path that allocates nothing once warm.

use std::sync::Arc;

use bytemuck::Zeroable as _;
use wgpu::util::DeviceExt as _;

use crate::{
    context::{DEPTH_FORMAT, FORMAT, RenderContext},
    mesh::{GpuMesh, MeshInstance, MeshUniformGpu, MorphGpu},
    scene::{Scene, View},
};

/// Everything kept from draw to draw.
#[derive(Default)]
pub(crate) struct FrameCache {
    attachments: Option<Attachments>,
    /// One per view drawn so far (more than this frame's views may be kept).
    pub(crate) views: Vec<ViewCache>,
    /// GPU buffers, textures and bind groups created so far (see `RenderContext::created`).
    pub(crate) created: u64,
}

/// The pass's depth target, and its multisampled colour target when drawing multisampled.
pub(crate) struct Attachments {
    size: [u32; 2],
    pub(crate) msaa: Option<wgpu::TextureView>,
    pub(crate) depth: wgpu::TextureView,
}

/// A view's buffers.
pub(crate) struct ViewCache {
    globals: wgpu::Buffer,
    pub(crate) bind: wgpu::BindGroup,
    pub(crate) ground: Instances,
    pub(crate) shadows: Instances,
    pub(crate) segments: Instances,
    pub(crate) discs: Instances,
    /// One per mesh drawn so far; the first `mesh_count` are this frame's.
    pub(crate) meshes: Vec<MeshCache>,
    pub(crate) mesh_count: usize,
    pub(crate) rect: [u32; 4],
}

/// An instance buffer and how many instances this frame draws from it.
#[derive(Default)]
pub(crate) struct Instances {
    pub(crate) buffer: Option<wgpu::Buffer>,
    pub(crate) count: u32,
}

/// One mesh's per-draw buffers.
pub(crate) struct MeshCache {
    pub(crate) mesh: Arc<GpuMesh>,
    skin: wgpu::Buffer,
    uniform: wgpu::Buffer,
    active: wgpu::Buffer,
    pub(crate) bind: wgpu::BindGroup,
    /// This frame's active targets, kept for its capacity.
    scratch: Vec<MorphGpu>,
}

/// Room for `bytes`, rounded up to a power of two (at least 256 bytes).
fn room(bytes: usize) -> u64 {
    (bytes.max(256).next_power_of_two()) as u64
}

impl FrameCache {
    /// This frame's views and attachments (after [`Self::prepare`]).
    pub(crate) fn parts(&self, views: usize) -> (&[ViewCache], Option<&Attachments>) {
        (&self.views[..views.min(self.views.len())], self.attachments.as_ref())
    }

    /// The attachments for a target of `size` pixels, made again only when the size changes.
    fn attachments(&mut self, ctx: &RenderContext, size: [u32; 2]) {
        if self.attachments.as_ref().is_some_and(|a| a.size != size) {
            self.attachments = None;
        }
        let created = &mut self.created;
        self.attachments.get_or_insert_with(|| {
            let extent = wgpu::Extent3d { width: size[0].max(1), height: size[1].max(1), depth_or_array_layers: 1 };
            let texture = |label, format| {
                ctx.device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some(label),
                        size: extent,
                        mip_level_count: 1,
                        sample_count: ctx.samples,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                        view_formats: &[],
                    })
                    .create_view(&wgpu::TextureViewDescriptor::default())
            };
            // Multisampled: a colour target of that many samples, resolved into the caller's.
            let msaa = (ctx.samples > 1).then(|| texture("retarget_msaa", FORMAT));
            *created += 1 + u64::from(msaa.is_some());
            Attachments { size, msaa, depth: texture("retarget_depth", DEPTH_FORMAT) }
        });
    }

    /// Writes this frame's scenes into the views' buffers (made or grown where needed), and
    /// makes the attachments for a target of `size` pixels where the size changed.
    pub(crate) fn prepare(&mut self, ctx: &RenderContext, scenes: &[(&Scene, View)], size: [u32; 2]) {
        self.attachments(ctx, size);
        while self.views.len() < scenes.len() {
            self.views.push(ViewCache::new(ctx));
            self.created += 2;
        }
        for ((scene, view), cache) in scenes.iter().zip(&mut self.views) {
            self.created += cache.write(ctx, scene, view);
        }
    }
}

impl ViewCache {
    fn new(ctx: &RenderContext) -> Self {
        let globals = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("retarget_globals"),
            size: std::mem::size_of::<crate::scene::GlobalsGpu>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("retarget_globals_bind"),
            layout: ctx.globals_layout(),
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });
        Self {
            globals,
            bind,
            ground: Instances::default(),
            shadows: Instances::default(),
            segments: Instances::default(),
            discs: Instances::default(),
            meshes: Vec::new(),
            mesh_count: 0,
            rect: [0; 4],
        }
    }

    /// This frame's contents; returns how many GPU objects had to be made.
    fn write(&mut self, ctx: &RenderContext, scene: &Scene, view: &View) -> u64 {
        ctx.queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&view.globals()));
        self.rect = view.rect;
        let mut made = 0;
        made += self.ground.write(ctx, "retarget_ground", bytemuck::cast_slice(&scene.ground), scene.ground.len());
        made += self.shadows.write(ctx, "retarget_shadows", bytemuck::cast_slice(&scene.shadows), scene.shadows.len());
        made +=
            self.segments.write(ctx, "retarget_segments", bytemuck::cast_slice(&scene.segments), scene.segments.len());
        made += self.discs.write(ctx, "retarget_discs", bytemuck::cast_slice(&scene.discs), scene.discs.len());
        // Light from above and behind the camera.
        let eye = view.camera.eye() - view.camera.target;
        let light = (eye.normalize_or_zero() + glam::Vec3::Y).normalize_or_zero();
        self.mesh_count = 0;
        for m in scene.meshes.iter().filter(|m| !m.skin.is_empty() && m.mesh.index_count > 0) {
            let k = self.mesh_count;
            let fits = self.meshes.get(k).is_some_and(|c| c.fits(m));
            if !fits {
                let c = MeshCache::new(ctx, m);
                made += 4;
                if k < self.meshes.len() {
                    self.meshes[k] = c;
                } else {
                    self.meshes.push(c);
                }
            }
            self.meshes[k].write(ctx, m, light);
            self.mesh_count += 1;
        }
        made
    }
}

impl Instances {
    /// Writes `count` instances (`bytes`), growing the buffer where it is too small; returns
    /// how many buffers were made (0 or 1).
    fn write(&mut self, ctx: &RenderContext, label: &str, bytes: &[u8], count: usize) -> u64 {
        self.count = u32::try_from(count).unwrap_or(u32::MAX);
        if count == 0 {
            return 0;
        }
        let mut made = 0;
        if self.buffer.as_ref().is_none_or(|b| b.size() < bytes.len() as u64) {
            self.buffer = Some(ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: room(bytes.len()),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            made = 1;
        }
        if let Some(b) = &self.buffer {
            ctx.queue.write_buffer(b, 0, bytes);
        }
        made
    }
}

impl MeshCache {
    fn new(ctx: &RenderContext, m: &MeshInstance) -> Self {
        let storage = |label, bytes: usize| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: room(bytes),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let skin = storage("retarget_skin", std::mem::size_of_val(m.skin.as_slice()));
        let active = storage("retarget_mesh_active_morphs", std::mem::size_of::<MorphGpu>() * m.morphs.len().max(1));
        let uniform = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("retarget_mesh_uniform"),
            contents: bytemuck::bytes_of(&MeshUniformGpu::zeroed()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let bind = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("retarget_mesh_bind"),
            layout: ctx.mesh_layout(),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: skin.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: uniform.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: m.mesh.morphs.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 5, resource: active.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&m.mesh.texture) },
                wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::Sampler(&m.mesh.sampler) },
            ],
        });
        Self { mesh: Arc::clone(&m.mesh), skin, uniform, active, bind, scratch: Vec::with_capacity(m.morphs.len()) }
    }

    /// Whether this frame's instance can be drawn with these buffers.
    fn fits(&self, m: &MeshInstance) -> bool {
        Arc::ptr_eq(&self.mesh, &m.mesh)
            && self.skin.size() >= std::mem::size_of_val(m.skin.as_slice()) as u64
            && self.active.size() >= (std::mem::size_of::<MorphGpu>() * m.morphs.len().max(1)) as u64
    }

    fn write(&mut self, ctx: &RenderContext, m: &MeshInstance, light: glam::Vec3) {
        ctx.queue.write_buffer(&self.skin, 0, bytemuck::cast_slice(&m.skin));
        self.scratch.clear();
        self.scratch.extend(
            m.morphs
                .iter()
                .filter(|(t, _)| *t < m.mesh.target_count)
                .map(|&(t, weight)| MorphGpu { base: t * m.mesh.vertex_count, weight }),
        );
        if !self.scratch.is_empty() {
            ctx.queue.write_buffer(&self.active, 0, bytemuck::cast_slice(&self.scratch));
        }
        // The buffers may be larger than this frame needs: the counts say how much is its.
        let uniform = MeshUniformGpu {
            color: m.mesh.color,
            light_dir: light.extend(0.0).to_array(),
            counts: [u32::try_from(m.skin.len()).unwrap_or(u32::MAX), self.scratch.len() as u32, 0, 0],
        };
        ctx.queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
    }
}
