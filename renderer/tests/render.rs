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
