//! The render context: device, queue and the pipelines, created once; offscreen rendering.
//!
//! Colours are display (sRGB-encoded) values written to an `Rgba8Unorm` target, which is what
//! egui-wgpu expects of user textures and what a PNG stores, so a colour given is the colour read
//! back. Segments draw first, then discs, both without depth test (an x-ray view of the
//! skeleton, as animation tools show it).

use wgpu::util::DeviceExt as _;

use crate::{
    frame::{FrameCache, Instances},
    mesh::{GpuMesh, MeshData, MeshVertexGpu},
    scene::{DiscGpu, Scene, SegmentGpu, View},
    shaders,
};

/// Depth format of the pass (meshes test and write it; lines and markers draw over them).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Colour format of every target this renderer draws into.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Why rendering could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter (no GPU and no software rasteriser).
    #[error("no graphics adapter found (install Mesa's lavapipe: mesa-vulkan-drivers): {0}")]
    NoAdapter(String),
    /// The device could not be created.
    #[error("cannot create the graphics device: {0}")]
    Device(String),
    /// Reading the image back failed.
    #[error("cannot read the image back: {0}")]
    Readback(String),
    /// Zero or huge size.
    #[error("image size {0}x{1} is not supported")]
    Size(u32, u32),
}

/// An RGBA8 image, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbaImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub pixels: Vec<u8>,
}

impl RgbaImage {
    /// The pixel at (x, y), or `None` outside the image.
    #[must_use]
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = ((y * self.width + x) * 4) as usize;
        self.pixels.get(i..i + 4).map(|p| [p[0], p[1], p[2], p[3]])
    }
}

struct Pipelines {
    lines: wgpu::RenderPipeline,
    discs: wgpu::RenderPipeline,
    mesh: wgpu::RenderPipeline,
    shadows: wgpu::RenderPipeline,
    globals_layout: wgpu::BindGroupLayout,
    mesh_layout: wgpu::BindGroupLayout,
}

/// Device, queue and pipelines.
pub struct RenderContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Adapter description, for logs ("Vulkan llvmpipe ...").
    pub adapter: String,
    pipelines: Pipelines,
    /// Multisample count of every pass (1 or 4).
    pub samples: u32,
    /// What draws keep for the next.
    frame: std::sync::Mutex<FrameCache>,
}

/// Whether 4x multisampling of the colour and depth formats is supported by `adapter`.
#[must_use]
pub fn msaa_supported(adapter: &wgpu::Adapter) -> bool {
    [FORMAT, DEPTH_FORMAT].iter().all(|f| adapter.get_texture_format_features(*f).flags.sample_count_supported(4))
}

fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    label: &str,
    source: &str,
    instance: wgpu::VertexBufferLayout<'_>,
    depth: wgpu::DepthStencilState,
    samples: u32,
) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            buffers: &[Some(instance)],
            compilation_options: wgpu::PipelineCompilationOptions::default(),
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(depth),
        multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            targets: &[Some(wgpu::ColorTargetState {
                format: FORMAT,
                blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
            compilation_options: wgpu::PipelineCompilationOptions::default(),
        }),
        multiview_mask: None,
        cache: None,
    })
}

impl RenderContext {
    /// Wraps an existing device (the studio's) and builds the pipelines.
    #[must_use]
    pub fn new(device: wgpu::Device, queue: wgpu::Queue, adapter: String) -> Self {
        Self::with_samples(device, queue, adapter, 1)
    }

    /// Like [`Self::new`], drawing with `samples`-times multisampling (1 or 4; check the
    /// adapter with [`msaa_supported`] first).
    #[must_use]
    pub fn with_samples(device: wgpu::Device, queue: wgpu::Queue, adapter: String, samples: u32) -> Self {
        let samples = if samples == 4 { 4 } else { 1 };
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("retarget_globals_layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let mesh_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("retarget_mesh_layout"),
            entries: &[
                // The skinning matrices.
                storage_entry(0),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                // Morph-target offsets of the mesh, and the draw's active targets.
                storage_entry(4),
                storage_entry(5),
            ],
        });
        let mesh_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("retarget_mesh_pipeline_layout"),
            bind_group_layouts: &[Some(&globals_layout), Some(&mesh_layout)],
            immediate_size: 0,
        });
        // Lines and markers draw over everything (an x-ray skeleton); meshes occlude themselves.
        let overlay = wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(false),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        };
        let solid = wgpu::DepthStencilState {
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            ..overlay.clone()
        };
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("retarget_pipeline_layout"),
            bind_group_layouts: &[Some(&globals_layout)],
            immediate_size: 0,
        });
        let lines = pipeline(
            &device,
            &layout,
            "retarget_lines",
            shaders::LINES,
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<SegmentGpu>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x3, 3 => Float32, 4 => Float32x4],
            },
            overlay.clone(),
            samples,
        );
        let discs = pipeline(
            &device,
            &layout,
            "retarget_discs",
            shaders::DISCS,
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<DiscGpu>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x4],
            },
            overlay,
            samples,
        );
        let shadows = pipeline(
            &device,
            &layout,
            "retarget_shadows",
            shaders::SHADOW,
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<DiscGpu>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x4],
            },
            wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            },
            samples,
        );
        let mesh = pipeline(
            &device,
            &mesh_pipeline_layout,
            "retarget_mesh",
            shaders::MESH,
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshVertexGpu>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32x4, 3 => Float32x4, 4 => Float32x2],
            },
            solid,
            samples,
        );
        Self {
            device,
            queue,
            adapter,
            pipelines: Pipelines { lines, discs, mesh, shadows, globals_layout, mesh_layout },
            samples,
            frame: std::sync::Mutex::new(FrameCache::default()),
        }
    }

    /// Uploads a mesh once; draw it through [`crate::MeshInstance`]s in scenes.
    #[must_use]
    pub fn upload_mesh(&self, data: &MeshData) -> std::sync::Arc<GpuMesh> {
        let vertices = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("retarget_mesh_vertices"),
            contents: bytemuck::cast_slice(&data.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("retarget_mesh_indices"),
            contents: bytemuck::cast_slice(&data.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        // The base-colour texture, or 1x1 white; sizes beyond the device's limit are left out.
        let max = self.device.limits().max_texture_dimension_2d;
        let (w, h, pixels) = match &data.texture {
            Some((w, h, px)) if *w > 0 && *h > 0 && *w <= max && *h <= max && px.len() == (*w * *h * 4) as usize => {
                (*w, *h, px.as_slice())
            }
            _ => (1, 1, &[255u8, 255, 255, 255][..]),
        };
        let texture = self.device.create_texture_with_data(
            &self.queue,
            &wgpu::TextureDescriptor {
                label: Some("retarget_base_color"),
                size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8Unorm,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            pixels,
        );
        let sampler = self.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("retarget_base_sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        // Morph offsets, target-major; targets whose length does not match are left out.
        let n = data.vertices.len();
        let targets: Vec<&Vec<[f32; 3]>> = data.morphs.iter().filter(|t| t.len() == n && n > 0).collect();
        let mut offsets: Vec<[f32; 4]> = Vec::with_capacity(targets.len() * n);
        for t in &targets {
            offsets.extend(t.iter().map(|d| [d[0], d[1], d[2], 0.0]));
        }
        if offsets.is_empty() {
            offsets.push([0.0; 4]);
        }
        let morphs = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("retarget_mesh_morphs"),
            contents: bytemuck::cast_slice(&offsets),
            usage: wgpu::BufferUsages::STORAGE,
        });
        std::sync::Arc::new(GpuMesh {
            vertices,
            indices,
            index_count: data.indices.len() as u32,
            color: data.color,
            texture: texture.create_view(&wgpu::TextureViewDescriptor::default()),
            sampler,
            morphs,
            vertex_count: n as u32,
            target_count: targets.len() as u32,
        })
    }

    /// A context of its own, without a window (tests, the CLI). Backends from `WGPU_BACKEND`,
    /// else Vulkan, Metal, DX12 and GL.
    pub fn headless() -> Result<Self, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY | wgpu::Backends::GL);
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::LowPower,
            compatible_surface: None,
            force_fallback_adapter: false,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let name = format!("{:?} {}", info.backend, info.name);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("retarget_headless"),
            // GPU timing where the adapter has it (`crate::timer`).
            required_features: adapter.features() & crate::timer::TIMER_FEATURES,
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let samples = if msaa_supported(&adapter) { 4 } else { 1 };
        Ok(Self::with_samples(device, queue, name, samples))
    }

    /// Records the draws of `scene` for `view` into a pass on `target` (whole texture; the view's
    /// rect becomes the viewport). `clear` clears the whole target first.
    /// `size` is the target's size in pixels (for the depth buffer). With multisampling the
    /// target's old content is not kept: give `clear`.
    ///
    /// The buffers a draw fills are kept for the next (see `frame.rs`): a frame like the last
    /// creates no GPU object. Their contents are written through the queue, so submit each
    /// draw's commands before the next draw.
    pub fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: [u32; 2],
        scenes: &[(&Scene, View)],
        clear: Option<[f32; 4]>,
    ) {
        let mut cache = self.frame.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let cache = &mut *cache;
        cache.prepare(self, scenes, size);
        let (views, Some(att)) = cache.parts(scenes.len()) else { return };
        let load = match clear {
            Some(c) => {
                wgpu::LoadOp::Clear(wgpu::Color { r: c[0].into(), g: c[1].into(), b: c[2].into(), a: c[3].into() })
            }
            // A fresh multisampled target has nothing to load: it starts transparent.
            None if att.msaa.is_some() => wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
            None => wgpu::LoadOp::Load,
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("retarget_pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: att.msaa.as_ref().unwrap_or(target),
                resolve_target: att.msaa.as_ref().map(|_| target),
                ops: wgpu::Operations { load, store: wgpu::StoreOp::Store },
                depth_slice: None,
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &att.depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            occlusion_query_set: None,
            timestamp_writes: None,
            multiview_mask: None,
        });
        let instances = |pass: &mut wgpu::RenderPass<'_>, pipeline: &wgpu::RenderPipeline, i: &Instances| {
            if let (Some(buf), n @ 1..) = (&i.buffer, i.count) {
                pass.set_pipeline(pipeline);
                pass.set_vertex_buffer(0, buf.slice(..));
                pass.draw(0..6, 0..n);
            }
        };
        for v in views {
            let [x, y, w, h] = v.rect;
            if w == 0 || h == 0 {
                continue;
            }
            pass.set_viewport(x as f32, y as f32, w as f32, h as f32, 0.0, 1.0);
            pass.set_scissor_rect(x, y, w, h);
            pass.set_bind_group(0, &v.bind, &[]);
            // Ground (grid, trajectories), then meshes over it, then the x-ray skeleton.
            instances(&mut pass, &self.pipelines.lines, &v.ground);
            instances(&mut pass, &self.pipelines.shadows, &v.shadows);
            for m in &v.meshes[..v.mesh_count] {
                pass.set_pipeline(&self.pipelines.mesh);
                pass.set_bind_group(1, &m.bind, &[]);
                pass.set_vertex_buffer(0, m.mesh.vertices.slice(..));
                pass.set_index_buffer(m.mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..m.mesh.index_count, 0, 0..1);
            }
            instances(&mut pass, &self.pipelines.lines, &v.segments);
            instances(&mut pass, &self.pipelines.discs, &v.discs);
        }
    }

    /// GPU objects (buffers, textures, bind groups) [`Self::draw`] has created so far: it stays
    /// the same from one frame to a like one.
    #[must_use]
    pub fn created(&self) -> u64 {
        self.frame.lock().map_or(0, |c| c.created)
    }

    pub(crate) fn globals_layout(&self) -> &wgpu::BindGroupLayout {
        &self.pipelines.globals_layout
    }

    pub(crate) fn mesh_layout(&self) -> &wgpu::BindGroupLayout {
        &self.pipelines.mesh_layout
    }

    /// Renders views into a new `width` x `height` image on `background`.
    pub fn render_to_image(
        &self,
        scenes: &[(&Scene, View)],
        width: u32,
        height: u32,
        background: [f32; 4],
    ) -> Result<RgbaImage, RenderError> {
        if width == 0 || height == 0 || width > 8192 || height > 8192 {
            return Err(RenderError::Size(width, height));
        }
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("retarget_offscreen"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("retarget_offscreen") });
        self.draw(&mut encoder, &view, [width, height], scenes, Some(background));
        let unpadded = width * 4;
        let padded = unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("retarget_readback"),
            size: u64::from(padded) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded), rows_per_image: None },
            },
            wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        );
        let index = self.queue.submit(std::iter::once(encoder.finish()));
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(index),
                timeout: Some(std::time::Duration::from_secs(30)),
            })
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(RenderError::Readback(e.to_string())),
            Err(e) => return Err(RenderError::Readback(e.to_string())),
        }
        let data = slice.get_mapped_range().map_err(|e| RenderError::Readback(format!("{e:?}")))?;
        let mut pixels = Vec::with_capacity((unpadded * height) as usize);
        for row in data.chunks_exact(padded as usize) {
            pixels.extend_from_slice(&row[..unpadded as usize]);
        }
        drop(data);
        buffer.unmap();
        Ok(RgbaImage { width, height, pixels })
    }
}

/// A read-only storage buffer the vertex stage reads.
fn storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}
