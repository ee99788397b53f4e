//! Headless rendering on a real adapter (lavapipe in CI): pixels checked at the projected joint
//! positions, with the same camera maths the renderer uses.

use glam::{Vec2, Vec3};
use retarget_renderer::{OrbitCamera, RenderContext, Scene, SkeletonStyle, View, pick};

fn context() -> Option<RenderContext> {
    match RenderContext::headless() {
        Ok(c) => Some(c),
        Err(e) => {
            assert!(std::env::var_os("CI").is_none(), "CI must have a graphics adapter (lavapipe): {e}");
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "skipped: {e}");
            None
        }
    }
}

const BACKGROUND: [f32; 4] = [0.1, 0.1, 0.12, 1.0];

fn to_u8(c: [f32; 4]) -> [u8; 4] {
    c.map(|x| (x * 255.0).round() as u8)
}

fn test_skeleton() -> (Vec<Vec3>, Vec<Option<usize>>, Vec<[f32; 4]>) {
    let p = vec![
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 1.5, 0.0),
        Vec3::new(-0.5, 1.4, 0.0),
        Vec3::new(0.5, 1.4, 0.0),
        Vec3::new(-0.15, 0.1, 0.05),
        Vec3::new(0.15, 0.1, -0.05),
    ];
    let parents = vec![None, Some(0), Some(1), Some(1), Some(0), Some(0)];
    let colors = vec![
        [1.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 1.0],
        [1.0, 1.0, 0.0, 1.0],
        [1.0, 0.0, 1.0, 1.0],
        [0.0, 1.0, 1.0, 1.0],
    ];
    (p, parents, colors)
}

#[test]
fn joints_have_their_colours_at_their_projected_positions() {
    let Some(ctx) = context() else { return };
    let (p, parents, colors) = test_skeleton();
    let mut scene = Scene::default();
    let style = SkeletonStyle { joint_colors: Some(colors.clone()), joint_radius_px: 6.0, ..Default::default() };
    scene.add_skeleton(&p, &parents, &style);
    let mut camera = OrbitCamera { yaw: 0.4, pitch: 0.2, ..Default::default() };
    camera.frame_all(&p);
    let view = View { camera, rect: [0, 0, 320, 240] };
    let img = ctx.render_to_image(&[(&scene, view)], 320, 240, BACKGROUND).expect("render");
    for (j, q) in p.iter().enumerate() {
        let px = view.project(*q).expect("in front");
        let got = img.pixel(px.x as u32, px.y as u32).expect("inside");
        assert_eq!(got, to_u8(colors[j]), "joint {j} at {px} on {}", ctx.adapter);
    }
    assert_eq!(img.pixel(2, 2), Some(to_u8(BACKGROUND)), "background in the corner");
    // Midway along the spine bone: the bone colour.
    let mid = view.project((p[0] + p[1]) * 0.5).expect("in front");
    assert_eq!(img.pixel(mid.x as u32, mid.y as u32), Some(to_u8(style.bone_color)));
}

#[test]
fn two_views_side_by_side_and_grid() {
    let Some(ctx) = context() else { return };
    let (p, parents, colors) = test_skeleton();
    let mut left = Scene::default();
    left.add_grid(Vec3::ZERO, 2.0, 0.5, 0.0, [0.3, 0.3, 0.3, 1.0]);
    left.add_skeleton(&p, &parents, &SkeletonStyle { joint_colors: Some(colors.clone()), ..Default::default() });
    let shifted: Vec<Vec3> = p.iter().map(|x| *x + Vec3::X * 0.1).collect();
    let mut right = Scene::default();
    right.add_skeleton(&shifted, &parents, &SkeletonStyle { joint_colors: Some(colors.clone()), ..Default::default() });
    let mut cam = OrbitCamera::default();
    cam.frame_all(&p);
    let (lv, rv) = (View { camera: cam, rect: [0, 0, 200, 200] }, View { camera: cam, rect: [200, 0, 200, 200] });
    let img = ctx.render_to_image(&[(&left, lv), (&right, rv)], 400, 200, BACKGROUND).expect("render");
    let a = lv.project(p[0]).expect("visible");
    let b = rv.project(shifted[0]).expect("visible");
    assert!(b.x > 200.0, "right view draws in the right half: {b}");
    assert_eq!(img.pixel(a.x as u32, a.y as u32), Some(to_u8(colors[0])));
    assert_eq!(img.pixel(b.x as u32, b.y as u32), Some(to_u8(colors[0])));
}

#[test]
fn picking_matches_the_drawn_joints() {
    let (p, _, _) = test_skeleton();
    let mut camera = OrbitCamera { yaw: -0.3, ..Default::default() };
    camera.frame_all(&p);
    let view = View { camera, rect: [0, 0, 640, 480] };
    for (j, q) in p.iter().enumerate() {
        let px = view.project(*q).expect("visible");
        assert_eq!(pick(&view, &p, px + Vec2::new(1.0, 1.0), 6.0), Some(j));
    }
}

/// A square in the XY plane facing +Z, every vertex on joint 1.
fn square(color: [f32; 4]) -> retarget_renderer::MeshData {
    let v = |x: f32, y: f32| retarget_renderer::MeshVertexGpu {
        position: [x, y, 0.0],
        normal: [0.0, 0.0, 1.0],
        joints: [1, 0, 0, 0],
        weights: [1.0, 0.0, 0.0, 0.0],
        uv: [0.0, 0.0],
    };
    retarget_renderer::MeshData {
        vertices: vec![v(-0.2, 0.8), v(0.2, 0.8), v(0.2, 1.2), v(-0.2, 1.2)],
        indices: vec![0, 1, 2, 0, 2, 3],
        color,
        texture: None,
        morphs: Vec::new(),
    }
}

#[test]
fn morph_targets_move_vertices_by_their_weights() {
    let Some(ctx) = context() else { return };
    let color = [0.8, 0.4, 0.2, 1.0];
    let mut data = square(color);
    // Target 0 does nothing; target 1 raises the top edge by 0.4.
    data.morphs = vec![vec![[0.0; 3]; 4], vec![[0.0; 3], [0.0; 3], [0.0, 0.4, 0.0], [0.0, 0.4, 0.0]]];
    let mesh = ctx.upload_mesh(&data);
    assert_eq!(mesh.target_count(), 2);
    let skin = vec![glam::Mat4::IDENTITY.to_cols_array(); 2];
    let camera = OrbitCamera { target: Vec3::new(0.0, 1.2, 0.0), distance: 2.5, ..Default::default() };
    let view = View { camera, rect: [0, 0, 240, 240] };
    let above = view.project(Vec3::new(0.0, 1.4, 0.0)).expect("visible");
    let inside = view.project(Vec3::new(0.0, 1.0, 0.0)).expect("visible");
    for (weights, raised) in [(vec![], false), (vec![1.0, 0.0], false), (vec![0.0, 1.0], true), (vec![0.0, 0.75], true)]
    {
        let mut scene = Scene::default();
        scene.add_morphed_mesh(&mesh, skin.clone(), &weights);
        let img = ctx.render_to_image(&[(&scene, view)], 240, 240, BACKGROUND).expect("render");
        let covered = img.pixel(above.x as u32, above.y as u32) != Some(to_u8(BACKGROUND));
        assert_eq!(covered, raised, "weights {weights:?}: 1.4 m high covered {covered}");
        assert_ne!(img.pixel(inside.x as u32, inside.y as u32), Some(to_u8(BACKGROUND)), "the square is there");
    }
}

#[test]
fn skinned_mesh_follows_its_joint_and_the_skeleton_draws_over_it() {
    let Some(ctx) = context() else { return };
    let color = [0.8, 0.4, 0.2, 1.0];
    let mesh = ctx.upload_mesh(&square(color));
    // Joint 1 moves the square half a metre to the right.
    let skin = vec![glam::Mat4::IDENTITY.to_cols_array(), glam::Mat4::from_translation(Vec3::X * 0.5).to_cols_array()];
    let mut scene = Scene::default();
    scene.add_mesh(&mesh, skin);
    // A bone crossing the square's centre, drawn over it.
    let bone = [Vec3::new(0.5, 0.9, 0.0), Vec3::new(0.5, 1.1, 0.0)];
    scene.add_skeleton(&bone, &[None, Some(0)], &SkeletonStyle::default());
    let camera = OrbitCamera { target: Vec3::new(0.25, 1.0, 0.0), distance: 2.5, ..Default::default() };
    let view = View { camera, rect: [0, 0, 320, 240] };
    let img = ctx.render_to_image(&[(&scene, view)], 320, 240, BACKGROUND).expect("render");
    // Where the skinned square is (right of the bone): the lit base colour.
    let at = view.project(Vec3::new(0.62, 1.0, 0.0)).expect("visible");
    let got = img.pixel(at.x as u32, at.y as u32).expect("inside");
    let eye = (camera.eye() - camera.target).normalize();
    let shade = 0.38 + 0.62 * (eye + Vec3::Y).normalize().dot(Vec3::Z).abs();
    for c in 0..3 {
        let want = color[c] * shade * 255.0;
        assert!((f32::from(got[c]) - want).abs() <= 3.0, "channel {c}: {got:?}, want {want} on {}", ctx.adapter);
    }
    // Where the square was in its bind pose: background (it moved with its joint).
    let old = view.project(Vec3::new(-0.1, 1.0, 0.0)).expect("visible");
    assert_eq!(img.pixel(old.x as u32, old.y as u32), Some(to_u8(BACKGROUND)));
    // The bone is on top of the mesh.
    let mid = view.project(Vec3::new(0.5, 1.0, 0.0)).expect("visible");
    assert_eq!(img.pixel(mid.x as u32, mid.y as u32), Some(to_u8(SkeletonStyle::default().bone_color)));
}

#[test]
fn nearer_mesh_hides_the_farther_one() {
    let Some(ctx) = context() else { return };
    let (red, blue) = ([0.9, 0.1, 0.1, 1.0], [0.1, 0.1, 0.9, 1.0]);
    let near = ctx.upload_mesh(&square(red));
    let far = ctx.upload_mesh(&square(blue));
    let at =
        |z: f32| vec![glam::Mat4::IDENTITY.to_cols_array(), glam::Mat4::from_translation(Vec3::Z * z).to_cols_array()];
    let camera = OrbitCamera { target: Vec3::new(0.0, 1.0, 0.0), distance: 2.5, ..Default::default() };
    let view = View { camera, rect: [0, 0, 200, 200] };
    let centre = view.project(Vec3::new(0.0, 1.0, 0.3)).expect("visible");
    // Drawn near first and far second, and the other way round: the near one wins both times.
    for order in [[(&near, 0.3), (&far, -0.3)], [(&far, -0.3), (&near, 0.3)]] {
        let mut scene = Scene::default();
        for (m, z) in order {
            scene.add_mesh(m, at(z));
        }
        let img = ctx.render_to_image(&[(&scene, view)], 200, 200, BACKGROUND).expect("render");
        let got = img.pixel(centre.x as u32, centre.y as u32).expect("inside");
        assert!(got[0] > 100 && got[2] < 60, "the red (near) square shows: {got:?}");
    }
}

#[test]
fn edges_are_antialiased_when_the_adapter_multisamples() {
    let Some(ctx) = context() else { return };
    println!("{}: {}x MSAA", ctx.adapter, ctx.samples);
    if ctx.samples == 1 {
        // An adapter without 4x MSAA draws single-sampled; nothing to check.
        return;
    }
    let mut scene = Scene::default();
    scene.add_segment(Vec3::new(-1.0, 0.8, 0.0), Vec3::new(1.0, 1.2, 0.0), 6.0, [1.0, 1.0, 1.0, 1.0]);
    let camera = OrbitCamera { target: Vec3::new(0.0, 1.0, 0.0), distance: 3.0, ..Default::default() };
    let view = View { camera, rect: [0, 0, 200, 200] };
    let img = ctx.render_to_image(&[(&scene, view)], 200, 200, [0.0, 0.0, 0.0, 1.0]).expect("render");
    // Down a column across the slanted line: some pixels are partly covered (grey, not black or white).
    let x = 100;
    let partial = (0..200).filter_map(|y| img.pixel(x, y)).filter(|p| p[0] > 20 && p[0] < 235).count();
    assert!(partial >= 1, "no blended edge pixels with {}x MSAA on {}", ctx.samples, ctx.adapter);
}

#[test]
fn contact_shadow_darkens_the_ground_under_a_foot_and_fades_out() {
    let Some(ctx) = context() else { return };
    let mut scene = Scene::default();
    scene.add_shadow(Vec3::ZERO, 0.3, [0.0, 0.0, 0.0, 0.6]);
    let camera = OrbitCamera { target: Vec3::ZERO, distance: 2.0, pitch: 0.8, ..Default::default() };
    let view = View { camera, rect: [0, 0, 200, 200] };
    let bg = [0.8, 0.8, 0.8, 1.0];
    let img = ctx.render_to_image(&[(&scene, view)], 200, 200, bg).expect("render");
    let at = |p: Vec3| {
        let q = view.project(p).expect("visible");
        img.pixel(q.x as u32, q.y as u32).expect("inside")[0]
    };
    let (centre, half, outside) = (at(Vec3::ZERO), at(Vec3::new(0.2, 0.0, 0.0)), at(Vec3::new(0.4, 0.0, 0.0)));
    assert!(f32::from(centre) < 0.8 * 255.0 * 0.5, "darkest at the centre: {centre}");
    assert!(half > centre && half < outside, "fading: {centre} < {half} < {outside}");
    assert_eq!(outside, to_u8(bg)[0], "nothing beyond the radius");
}

#[test]
fn base_colour_texture_is_sampled_by_uv() {
    let Some(ctx) = context() else { return };
    let mut data = square([1.0, 1.0, 1.0, 1.0]);
    // Left half of the texture red, right half blue; u runs left to right across the square.
    for (v, u) in data.vertices.iter_mut().zip([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]) {
        v.uv = u;
    }
    data.texture = Some((2, 1, vec![255, 0, 0, 255, 0, 0, 255, 255]));
    let mesh = ctx.upload_mesh(&data);
    let mut scene = Scene::default();
    scene.add_mesh(&mesh, vec![glam::Mat4::IDENTITY.to_cols_array(); 2]);
    let camera = OrbitCamera { target: Vec3::new(0.0, 1.0, 0.0), distance: 1.5, ..Default::default() };
    let view = View { camera, rect: [0, 0, 200, 200] };
    let img = ctx.render_to_image(&[(&scene, view)], 200, 200, BACKGROUND).expect("render");
    let at = |x: f32| {
        let q = view.project(Vec3::new(x, 1.0, 0.0)).expect("visible");
        img.pixel(q.x as u32, q.y as u32).expect("inside")
    };
    let (left, right) = (at(-0.15), at(0.15));
    assert!(left[0] > 150 && left[2] < 60, "left quarter samples red: {left:?}");
    assert!(right[2] > 150 && right[0] < 60, "right quarter samples blue: {right:?}");
}

#[test]
fn the_gpu_timer_times_a_frame_where_the_adapter_has_timestamps() {
    let Some(ctx) = context() else { return };
    let Some(mut timer) = retarget_renderer::GpuTimer::new(&ctx.device, &ctx.queue) else {
        eprintln!("skipped: {} has no timestamp queries", ctx.adapter);
        return;
    };
    let (p, parents, colors) = test_skeleton();
    let mut scene = Scene::default();
    scene.add_skeleton(&p, &parents, &SkeletonStyle { joint_colors: Some(colors), ..SkeletonStyle::default() });
    let view =
        View { camera: OrbitCamera { target: Vec3::Y, distance: 4.0, ..Default::default() }, rect: [0, 0, 320, 240] };
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("timer_target"),
        size: wgpu::Extent3d { width: 320, height: 240, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: retarget_renderer::FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let target = texture.create_view(&wgpu::TextureViewDescriptor::default());
    // Nothing is known before a frame is timed; a frame's time arrives once the GPU is done.
    assert_eq!(timer.poll(&ctx.device), None);
    let mut got = None;
    for _ in 0..5 {
        let mut encoder = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("timed") });
        timer.begin(&mut encoder);
        ctx.draw(&mut encoder, &target, [320, 240], &[(&scene, view)], Some(BACKGROUND));
        timer.end(&mut encoder);
        let index = ctx.queue.submit(std::iter::once(encoder.finish()));
        timer.submitted();
        let _ = ctx.device.poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None });
        got = timer.poll(&ctx.device).or(got);
    }
    let ms = got.expect("a timed frame");
    println!("{}: a frame took {ms:.3} ms on the GPU", ctx.adapter);
    assert!(ms > 0.0 && ms < 10_000.0, "{ms} ms");
}

#[test]
fn a_frame_like_the_last_creates_nothing_and_draws_the_same() {
    let Some(ctx) = context() else { return };
    let mut data = square([0.8, 0.4, 0.2, 1.0]);
    data.morphs = vec![vec![[0.0, 0.1, 0.0]; 4], vec![[0.1, 0.0, 0.0]; 4]];
    let mesh = ctx.upload_mesh(&data);
    let skin = vec![glam::Mat4::IDENTITY.to_cols_array(); 2];
    let (p, parents, colors) = test_skeleton();
    let scene = |grid: f32, weights: &[f32]| {
        let mut s = Scene::default();
        s.add_grid(Vec3::ZERO, grid, 0.25, 0.0, [0.3, 0.3, 0.3, 1.0]);
        s.add_shadow(Vec3::ZERO, 0.2, [0.0, 0.0, 0.0, 0.5]);
        s.add_morphed_mesh(&mesh, skin.clone(), weights);
        s.add_skeleton(&p, &parents, &SkeletonStyle { joint_colors: Some(colors.clone()), ..SkeletonStyle::default() });
        s
    };
    let camera = OrbitCamera { target: Vec3::Y, distance: 3.0, ..Default::default() };
    let views = [View { camera, rect: [0, 0, 160, 240] }, View { camera, rect: [160, 0, 160, 240] }];
    let render = |a: &Scene, b: &Scene| {
        ctx.render_to_image(&[(a, views[0]), (b, views[1])], 320, 240, BACKGROUND).expect("render")
    };
    let (small, morphed) = (scene(1.0, &[0.5]), scene(1.0, &[0.5, 0.7]));
    let first = render(&small, &morphed);
    let made = ctx.created();
    assert!(made > 0);
    // The same frame again, and one with other morph weights: nothing new, the same pixels.
    assert_eq!(render(&small, &morphed), first);
    let other = render(&morphed, &small);
    assert_eq!(ctx.created(), made, "a like frame made GPU objects");
    assert_ne!(other, first, "the weights moved the squares");
    // A frame with more grid lines grows one buffer once; then nothing again.
    let big = scene(2.0, &[0.5]);
    let grown = render(&big, &small);
    assert!(ctx.created() > made && ctx.created() <= made + 2, "{} -> {}", made, ctx.created());
    let made = ctx.created();
    assert_eq!(render(&big, &small), grown);
    // One view where there were two, then the first frame again: nothing new, and the first
    // frame's pixels (what an old, larger buffer still holds is not drawn).
    let _ = ctx.render_to_image(&[(&small, views[0])], 320, 240, BACKGROUND).expect("render");
    assert_eq!(render(&small, &morphed), first);
    assert_eq!(ctx.created(), made);
}
