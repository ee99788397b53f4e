//! Frames per second of the studio's viewport (issue [4/6]): two 50k-triangle skinned
//! characters side by side with skeletons, a grid, foot paths and contact shadows, at
//! 1280×720, drawn, submitted and waited for, on whatever adapter `RenderContext::headless`
//! finds (lavapipe on the CI machine). Throughput is in frames. Where the adapter has
//! timestamp queries, the GPU's own time per frame is printed too.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Mat4, Quat, Vec3};
use retarget_renderer::{GpuTimer, MeshData, MeshVertexGpu, OrbitCamera, RenderContext, Scene, SkeletonStyle, View};

/// A bent tube of about `tris` triangles skinned to two joints (bottom half, top half).
fn tube(tris: usize) -> MeshData {
    let around = 64usize;
    let along = tris / (2 * around);
    let mut vertices = Vec::new();
    for i in 0..=along {
        let v = i as f32 / along as f32;
        for k in 0..around {
            let a = k as f32 / around as f32 * std::f32::consts::TAU;
            let (c, s) = (a.cos(), a.sin());
            let w = v.clamp(0.0, 1.0);
            vertices.push(MeshVertexGpu {
                position: [0.15 * c, 1.7 * v, 0.15 * s],
                normal: [c, 0.0, s],
                joints: [0, 1, 0, 0],
                weights: [1.0 - w, w, 0.0, 0.0],
                uv: [k as f32 / around as f32, v],
            });
        }
    }
    let mut indices = Vec::new();
    for i in 0..along as u32 {
        for k in 0..around as u32 {
            let k1 = (k + 1) % around as u32;
            let (a, b) = (i * around as u32 + k, i * around as u32 + k1);
            let (c, d) = (a + around as u32, b + around as u32);
            indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    MeshData { vertices, indices, color: [0.7, 0.7, 0.75, 1.0], texture: None, morphs: Vec::new() }
}

fn bench(c: &mut Criterion) {
    let Ok(ctx) = RenderContext::headless() else {
        eprintln!("no adapter: nothing to measure");
        return;
    };
    let (w, h) = (1280u32, 720u32);
    let mesh = ctx.upload_mesh(&tube(50_000));
    let skeleton: Vec<Vec3> = (0..65).map(|i| Vec3::new(0.05 * (i % 5) as f32, 0.03 * i as f32, 0.0)).collect();
    let parents: Vec<Option<usize>> = (0..65).map(|i| if i == 0 { None } else { Some(i - 1) }).collect();
    let path: Vec<Vec3> = (0..600).map(|i| Vec3::new(0.1 * (i as f32 * 0.05).sin(), 0.0, i as f32 * 0.01)).collect();
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("bench_target"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: retarget_renderer::FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let target = texture.create_view(&wgpu::TextureViewDescriptor::default());
    println!("adapter {}, {}x MSAA, {} triangles per character", ctx.adapter, ctx.samples, 50_000);
    let mut g = c.benchmark_group("viewport_1280x720_two_50k_characters");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1));
    let single = RenderContext::with_samples(ctx.device.clone(), ctx.queue.clone(), ctx.adapter.clone(), 1);
    let mesh1 = single.upload_mesh(&tube(50_000));
    for (label, ctx, mesh) in
        [(format!("frame_{}x_msaa", ctx.samples), &ctx, &mesh), ("frame_1x_msaa".to_string(), &single, &mesh1)]
    {
        let frame = |t: f32, timer: Option<&mut GpuTimer>| {
            let skin =
                [Mat4::IDENTITY, Mat4::from_rotation_translation(Quat::from_rotation_z(0.4 * t.sin()), Vec3::Y * 0.2)]
                    .map(|m| m.to_cols_array())
                    .to_vec();
            let scenes: Vec<Scene> = (0..2)
                .map(|_| {
                    let mut s = Scene::default();
                    s.add_grid(Vec3::ZERO, 2.0, 0.25, 0.0, [0.3, 0.3, 0.3, 1.0]);
                    s.add_polyline(&path, 2.0, [0.3, 0.9, 0.5, 1.0]);
                    s.add_shadow(Vec3::ZERO, 0.2, [0.0, 0.0, 0.0, 0.5]);
                    s.add_mesh(mesh, skin.clone());
                    s.add_skeleton(&skeleton, &parents, &SkeletonStyle::default());
                    s
                })
                .collect();
            let cam = OrbitCamera { target: Vec3::Y, distance: 3.0, ..Default::default() };
            let views =
                [View { camera: cam, rect: [0, 0, w / 2, h] }, View { camera: cam, rect: [w / 2, 0, w / 2, h] }];
            let list: Vec<(&Scene, View)> = scenes.iter().zip(views).collect();
            let mut encoder =
                ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("bench") });
            let mut timer = timer;
            if let Some(t) = timer.as_deref_mut() {
                t.begin(&mut encoder);
            }
            ctx.draw(&mut encoder, &target, [w, h], &list, Some([0.1, 0.1, 0.1, 1.0]));
            if let Some(t) = timer.as_deref_mut() {
                t.end(&mut encoder);
            }
            let index = ctx.queue.submit(std::iter::once(encoder.finish()));
            if let Some(t) = timer {
                t.submitted();
            }
            let _ = ctx.device.poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None });
        };
        let mut t = 0.0f32;
        g.bench_function(&label, |b| {
            b.iter(|| {
                t += 0.05;
                frame(t, None);
            });
        });
        // The GPU's own time per frame, from timestamps around the frame's passes.
        match GpuTimer::new(&ctx.device, &ctx.queue) {
            Some(mut timer) => {
                let mut times = Vec::new();
                for k in 0..20 {
                    frame(k as f32 * 0.05, Some(&mut timer));
                    if let Some(ms) = timer.poll(&ctx.device) {
                        times.push(ms);
                    }
                }
                let mean = times.iter().sum::<f32>() / times.len().max(1) as f32;
                println!("{label}: GPU time {mean:.1} ms per frame (timestamps, {} frames)", times.len());
            }
            None => println!("{label}: the adapter has no timestamp queries; GPU time not measured"),
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
