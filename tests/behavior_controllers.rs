//! Acceptance (issue [8], point 1, controllers part): the behavior battery — gaze settling on
//! targets within the joint limits, nods and shakes, reaches at three heights with both hands,
//! and out-of-range reaches reported — on corpus characters of different rigs.

use retarget_core::mapping::{JointMap, auto_map_imported};
use retarget_tests::{corpus, load};

#[test]
fn the_battery_passes_on_corpus_characters_of_different_rigs() {
    let Some(c) = corpus("the_battery_passes_on_corpus_characters_of_different_rigs") else { return };
    let rigs = [
        "mixamo-xbot__Xbot.glb",                   // Mixamo, glTF
        "mixamo-fbx-legacy__mutant.FBX",           // Mixamo, FBX, asymmetric arms
        "ue4-mannequin__SK_Mannequin.FBX",         // Unreal, twist joints
        "vrm0-godette__Godette_vrm_v4.vrm",        // VRM with eyes
        "rigify-metarig-style__3DGodotRobot.glb",  // Blender rigify
        "rocketbox-biped__UbiqRobotRocketbox.fbx", // 3ds Max Biped
        "gdquest-mannequiny__mannequiny.glb",      // Godot
    ];
    for name in rigs {
        let im = load(&c.join("models").join(name));
        let map = JointMap::from_report(&auto_map_imported(&im));
        let body = retarget_core::behavior::controllers::Body::new(&im.skeleton, &im.frame, &map)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let results = retarget_core::behavior::controllers::battery(&body, &im.skeleton, im.skeleton.rest_local());
        assert_eq!(results.len(), 14, "{name}");
        for r in &results {
            assert!(r.pass, "{name}: {}: {:.3} {} (bar {})", r.name, r.value, r.unit, r.bar);
        }
    }
}
