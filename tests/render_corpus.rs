//! Acceptance (issue [4/6], renderer): skinned corpus characters render headless on a real
//! adapter (lavapipe in CI): every humanoid glTF/GLB/VRM covers a sane share of the frame
//! (nothing exploded or stretched to infinity), and raising an arm changes the pixels where the
//! arm goes and nowhere near the feet.

use glam::{Quat, Vec3};
use retarget_app::render::{add_meshes, skinned_meshes, world_positions};
use retarget_core::{
    Imported, Transform,
    mapping::{self, JointMap},
    retarget::{world_fk, world_from_model},
};
use retarget_renderer::{OrbitCamera, RenderContext, RgbaImage, Scene, View};
use retarget_tests::{corpus, files_with, labels, load};

const BG: [f32; 4] = [0.0, 0.0, 0.0, 1.0];
const SIZE: u32 = 256;

fn context() -> Option<RenderContext> {
    match RenderContext::headless() {
        Ok(c) => Some(c),
        Err(e) => {
            assert!(std::env::var_os("CI").is_none(), "CI must have a graphics adapter (lavapipe): {e}");
            eprintln!("skipped: {e}");
            None
        }
    }
}

fn render(ctx: &RenderContext, im: &Imported, pose: &[Transform], camera: OrbitCamera) -> RgbaImage {
    let uploaded = retarget_app::render::upload(ctx, im);
    let mut scene = Scene::default();
    add_meshes(&mut scene, im, pose, &uploaded);
    let view = View { camera, rect: [0, 0, SIZE, SIZE] };
    ctx.render_to_image(&[(&scene, view)], SIZE, SIZE, BG).expect("render")
}

fn covered(img: &RgbaImage, x: u32, y: u32) -> bool {
    img.pixel(x, y).is_some_and(|p| p[..3] != [0, 0, 0])
}

fn framed(points: &[Vec3]) -> OrbitCamera {
    let mut c = OrbitCamera { yaw: 0.0, pitch: 0.1, ..Default::default() };
    c.frame_all(points);
    c
}

#[test]
fn every_humanoid_character_renders_with_plausible_coverage() {
    let Some(c) = corpus("every_humanoid_character_renders_with_plausible_coverage") else { return };
    let Some(ctx) = context() else { return };
    let mut checked = 0;
    for f in files_with(&c.join("models"), &["gltf", "glb", "vrm"]) {
        if labels(&f).get("humanoid").and_then(serde_json::Value::as_bool) != Some(true) {
            continue;
        }
        let im = load(&f);
        let triangles: usize = skinned_meshes(&im).iter().map(|(d, _, _)| d.indices.len() / 3).sum();
        if triangles < 100 {
            continue;
        }
        let pose = im.skeleton.rest_local().to_vec();
        let p = world_positions(&im, &pose);
        let img = render(&ctx, &im, &pose, framed(&p));
        let n = (0..SIZE).flat_map(|y| (0..SIZE).map(move |x| (x, y))).filter(|&(x, y)| covered(&img, x, y)).count();
        let share = n as f32 / (SIZE * SIZE) as f32;
        println!("{}: {triangles} triangles cover {:.1}% of the frame", f.display(), share * 100.0);
        assert!(share > 0.02, "{}: the character covers only {:.2}% of the frame", f.display(), share * 100.0);
        assert!(share < 0.7, "{}: {:.0}% covered: something is stretched", f.display(), share * 100.0);
        // The frame's border stays clear: the skeleton framing holds the mesh.
        let border = (0..SIZE).filter(|&i| covered(&img, i, 0) || covered(&img, 0, i)).count();
        assert!(border < SIZE as usize / 4, "{}: the mesh runs off the frame", f.display());
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} characters with meshes");
}

#[test]
fn raising_an_arm_changes_the_pixels_where_the_arm_goes() {
    let Some(c) = corpus("raising_an_arm_changes_the_pixels_where_the_arm_goes") else { return };
    let Some(ctx) = context() else { return };
    let im = load(&c.join("models/mixamo-xbot__Xbot.glb"));
    let map = JointMap::from_report(&mapping::auto_map_imported(&im));
    let j = |b: &str| mapping::bone(b).and_then(|b| map.get(b)).expect("mapped");
    let (arm, hand, foot) = (j("leftUpperArm"), j("leftHand"), j("rightFoot"));
    let rest = im.skeleton.rest_local().to_vec();
    // Raise the left arm 80 degrees about the character's forward axis (world Z), in place.
    let n = im.skeleton.len();
    let (mut r, mut p, mut s) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
    let world = world_from_model(&im.frame);
    world_fk(&im.skeleton, &rest, world, im.frame.metres_per_unit, &mut r, &mut p, &mut s);
    let parent = im.skeleton.parent(arm).map_or(world, |q| r[q]);
    let lift = Quat::from_rotation_z(80f32.to_radians());
    let mut raised = rest.clone();
    raised[arm].rotation = (parent.inverse() * lift * parent * rest[arm].rotation).normalize();
    let rest_p = world_positions(&im, &rest);
    let raised_p = world_positions(&im, &raised);
    assert!(raised_p[hand].y > rest_p[hand].y + 0.3, "the hand goes up");
    let mut all = rest_p.clone();
    all.extend(&raised_p);
    let camera = framed(&all);
    let (a, b) = (render(&ctx, &im, &rest, camera), render(&ctx, &im, &raised, camera));
    let view = View { camera, rect: [0, 0, SIZE, SIZE] };
    let px = |q: Vec3| view.project(q).expect("visible");
    // Where the raised hand is: covered now, background before.
    let h = px(raised_p[hand]);
    assert!(covered(&b, h.x as u32, h.y as u32) && !covered(&a, h.x as u32, h.y as u32), "hand at {h}");
    // Around the other foot: nothing changed.
    let f = px(rest_p[foot]);
    for dy in -6i32..=6 {
        for dx in -6i32..=6 {
            let (x, y) = ((f.x as i32 + dx) as u32, (f.y as i32 + dy) as u32);
            assert_eq!(a.pixel(x, y), b.pixel(x, y), "pixel ({x}, {y}) near the right foot changed");
        }
    }
}
