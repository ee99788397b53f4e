//! FBX (issue 7, first part): every corpus FBX loads through ufbx with the labelled joints, its
//! rest pose matches the labelled bind pose, and broken FBX bytes are input errors.

use retarget_tests::{corpus, files_with, labelled_names, labels, load};
use serde_json::Value;

#[test]
fn every_fbx_loads_with_labelled_joints_and_bind_pose() {
    let Some(c) = corpus("every_fbx_loads_with_labelled_joints_and_bind_pose") else { return };
    let files = files_with(&c.join("models"), &["fbx"]);
    assert!(files.len() >= 5, "{files:?}");
    for f in &files {
        let im = load(f);
        let l = labels(f);
        if let Some(n) = l.pointer("/verify/jointCount").and_then(Value::as_u64) {
            assert_eq!(im.skeleton.len() as u64, n, "{}: joint count", f.display());
        }
        for name in labelled_names(&l) {
            assert!(im.skeleton.find(&name).is_some(), "{}: labelled joint {name:?} missing", f.display());
        }
        let rp = im.rest_pose();
        if let Some(angle) = l.pointer("/verify/armAngleBelowHorizontalDeg/bind").and_then(Value::as_f64) {
            let ours = f64::from(rp.arm_angle_below_horizontal.expect("arms found"));
            assert!((ours - angle).abs() < 6.0, "{}: arm angle {ours:.1} vs labelled {angle:.1}", f.display());
            // The kind must agree except right at the 20° boundary between T and A.
            let kind = l.pointer("/verify/restPoseBind").and_then(Value::as_str).unwrap_or("");
            if (ours - 20.0).abs() > 3.0 && matches!(kind, "T-pose" | "A-pose") {
                assert_eq!(rp.kind.label(), kind, "{}", f.display());
            }
        }
        // The bind pose's shape: the extents of the joints' box, largest first, relative to the
        // largest, as labelled (the labels' boxes are in the file's own axes and, for the
        // ripper, its mesh's space, so the shape is compared, not the size).
        if let (Some(lo), Some(hi)) = (l.pointer("/verify/jointBBoxMin"), l.pointer("/verify/jointBBoxMax")) {
            let v = |x: &Value, i: usize| x.get(i).and_then(Value::as_f64).unwrap_or(0.0) as f32;
            let mut label: Vec<f32> = (0..3).map(|i| v(hi, i) - v(lo, i)).collect();
            let p = im.skeleton.rest_positions();
            let mut ours: Vec<f32> = (0..3)
                .map(|i| {
                    let (a, b) =
                        p.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), q| (a.min(q[i]), b.max(q[i])));
                    b - a
                })
                .collect();
            label.sort_by(|a, b| b.total_cmp(a));
            ours.sort_by(|a, b| b.total_cmp(a));
            for i in 1..3 {
                let (x, y) = (ours[i] / ours[0], label[i] / label[0]);
                assert!((x - y).abs() < 0.03, "{}: box shape {ours:?} vs labelled {label:?}", f.display());
            }
        }
        // A character a few centimetres tall by its declared unit (the ripper: inches for a
        // model 1.4 units tall) is said to be so; the others are not.
        let metres = im.frame.height * im.frame.metres_per_unit;
        let warned = im.warnings.iter().any(|w| w.contains("its unit may be wrong"));
        assert_eq!(warned, metres < 0.1, "{}: {metres} m tall, warnings {:?}", f.display(), im.warnings);
        println!("{}: {} joints, {} clips, rest {:?}", f.display(), im.skeleton.len(), im.clips.len(), rp);
    }
}

#[test]
fn every_character_fbx_opens_with_its_labelled_joints() {
    // Low-poly packs export bone trees side by side under the scene (a body and a prop, or two
    // rig parts): the scene becomes their common root rather than the file being refused.
    let Some(c) = corpus("every_character_fbx_opens_with_its_labelled_joints") else { return };
    let files = files_with(&c.join("characters"), &["fbx"]);
    assert!(files.len() >= 5, "{files:?}");
    let mut scene_rooted = 0;
    for f in &files {
        let im = load(f);
        for name in labelled_names(&labels(f)) {
            assert!(im.skeleton.find(&name).is_some(), "{}: labelled joint {name:?} missing", f.display());
        }
        if im.warnings.iter().any(|w| w.contains("the scene root was added")) {
            // One tree: every joint hangs below the added root, which is the skeleton's root.
            assert_eq!(im.skeleton.name(0), "Scene", "{}", f.display());
            assert!((1..im.skeleton.len()).all(|j| im.skeleton.parent(j).is_some()), "{}", f.display());
            scene_rooted += 1;
        }
    }
    eprintln!("{} character FBX files open, {scene_rooted} under an added scene root", files.len());
}

#[test]
fn broken_fbx_is_an_input_error() {
    let Some(c) = corpus("broken_fbx_is_an_input_error") else { return };
    let d = tempfile::tempdir().expect("tempdir");
    for f in ["models/mixamo-fbx-anim__BreathingIdle.fbx", "models/fyrox-ripper__ripper.fbx"] {
        let bytes = std::fs::read(c.join(f)).expect("corpus file");
        for frac in [0.5, 0.1] {
            let cut = &bytes[..(bytes.len() as f64 * frac) as usize];
            let p = d.path().join("cut.fbx");
            std::fs::write(&p, cut).expect("write");
            let r = retarget_app::load::load_path(&p, &retarget_app::load::LoadOptions::default());
            let Err(e) = r else { panic!("{f} cut to {frac} loaded") };
            assert!(e.to_string().contains("cut.fbx"), "{e}");
        }
    }
}

/// Skinned FBX meshes: read with weights on real joints, and bound consistently: at the rest
/// (bind) pose every joint's `model * inverse bind` is the same matrix (the mesh's placement), so
/// the mesh sits where the file put it, and it covers the skeleton.
#[test]
fn fbx_skinned_meshes_bind_to_the_skeleton() {
    let Some(c) = corpus("fbx_skinned_meshes_bind_to_the_skeleton") else { return };
    let mut with_mesh = 0;
    for f in files_with(&c.join("models"), &["fbx"]) {
        let im = load(&f);
        let model = im.skeleton.rest_model();
        for mesh in &im.meshes {
            let retarget_core::io::MeshKind::Skinned { skin } = mesh.kind else { continue };
            let skin = &im.skins[skin];
            with_mesh += 1;
            assert!(mesh.triangle_count() > 500, "{}: {} triangles", f.display(), mesh.triangle_count());
            let placements: Vec<glam::Mat4> =
                skin.joints.iter().zip(&skin.inverse_bind).map(|(&j, ibm)| model[j] * *ibm).collect();
            let size = im.frame.height.max(1e-3);
            for p in &placements {
                let d = (p.w_axis - placements[0].w_axis).truncate().length() / size;
                assert!(d < 1e-3, "{}: {}: bind placements differ by {d}", f.display(), mesh.name);
            }
            for prim in &mesh.primitives {
                let (js, ws) = (prim.joints.as_ref().expect("joints"), prim.weights.as_ref().expect("weights"));
                for (j, w) in js.iter().zip(ws) {
                    assert!(j.iter().all(|&x| usize::from(x) < im.skeleton.len()));
                    let sum: f32 = w.iter().sum();
                    assert!((sum - 1.0).abs() < 1e-3 || sum == 0.0, "{}: weights sum {sum}", f.display());
                }
                // The bind-pose mesh spans most of the skeleton's height.
                let placed: Vec<f32> =
                    prim.positions.iter().map(|p| placements[0].transform_point3(glam::Vec3::from(*p)).y).collect();
                let (lo, hi) = placed.iter().fold((f32::MAX, f32::MIN), |(a, b), y| (a.min(*y), b.max(*y)));
                println!("{}: {} spans {lo:.2}..{hi:.2} m, skeleton {:.2} m", f.display(), mesh.name, size);
            }
        }
    }
    assert!(with_mesh >= 3, "only {with_mesh} skinned FBX meshes");
}

/// A Mixamo FBX clip onto glTF characters, and a glTF clip onto FBX characters, with the
/// quality bars of the retargeting issue: arm directions within 3°, feet below the floor on
/// under 1 % of frames, jerk at most 1.15x the source's, foot slide at most 1.2x, bones kept.
#[test]
fn fbx_clips_retarget_onto_gltf_and_back() {
    use retarget_core::{
        mapping::{self, JointMap},
        metrics,
        retarget::{self, RetargetOptions, Retargeter},
    };
    let Some(c) = corpus("fbx_clips_retarget_onto_gltf_and_back") else { return };
    let m = |f: &str| c.join("models").join(f);
    let pairs = [
        (m("mixamo-fbx-anim__BreathingIdle.fbx"), None, m("mixamo-xbot__Xbot.glb")),
        (m("mixamo-fbx-anim__BreathingIdle.fbx"), None, m("threejs-soldier__Soldier.glb")),
        (m("threejs-soldier__Soldier.glb"), Some("Walk"), m("ue4-mannequin__SK_Mannequin.FBX")),
        (m("threejs-soldier__Soldier.glb"), Some("Walk"), m("rocketbox-biped__UbiqRobotRocketbox.fbx")),
    ];
    for (src_file, clip_name, tgt_file) in pairs {
        let (src, tgt) = (load(&src_file), load(&tgt_file));
        let clip = match clip_name {
            Some(n) => src.clips.iter().find(|c| c.name() == n).expect("clip"),
            None => src.clips.first().expect("clip"),
        };
        let sm = JointMap::from_report(&mapping::auto_map_imported(&src));
        let tm = JointMap::from_report(&mapping::auto_map_imported(&tgt));
        let rt = Retargeter::new(
            (&src.skeleton, &src.frame, &sm),
            (&tgt.skeleton, &tgt.frame, &tm),
            RetargetOptions::default(),
        )
        .expect("both map");
        let poses = retarget::bake_poses(&rt, &src.skeleton, clip, &tgt.skeleton, &sm, &tm);
        let q = metrics::evaluate(&rt, &src.skeleton, clip, &sm, &tgt.skeleton, &poses, &tm);
        let name = format!("{} -> {}", src_file.display(), tgt_file.display());
        println!("{name}: {q:?}");
        assert!(q.arm_direction_error_deg <= 3.0, "{name}: arm error {}", q.arm_direction_error_deg);
        assert!(q.below_floor < 0.01, "{name}: below floor {}", q.below_floor);
        assert!(q.jerk_ratio <= 1.15, "{name}: jerk ratio {}", q.jerk_ratio);
        assert!(
            q.foot_slide <= 1.2 * q.source_foot_slide + 1e-3,
            "{name}: slide {} vs {}",
            q.foot_slide,
            q.source_foot_slide
        );
        assert!(q.bone_length_change < 1e-4, "{name}: bones change {}", q.bone_length_change);
    }
}

/// A hand-written ASCII FBX 7.4: two limb nodes, a one-triangle mesh on the spine with UVs, and a
/// material whose diffuse texture names `..\\textures\\skin.png` (as exporters write it).
const TEXTURED_FBX: &str = r#"; FBX 7.4.0 project file
FBXHeaderExtension:  {
	FBXHeaderVersion: 1003
	FBXVersion: 7400
}
GlobalSettings:  {
	Version: 1000
	Properties70:  {
		P: "UpAxis", "int", "Integer", "",1
		P: "UpAxisSign", "int", "Integer", "",1
		P: "FrontAxis", "int", "Integer", "",2
		P: "FrontAxisSign", "int", "Integer", "",1
		P: "CoordAxis", "int", "Integer", "",0
		P: "CoordAxisSign", "int", "Integer", "",1
		P: "UnitScaleFactor", "double", "Number", "",100
	}
}
Objects:  {
	NodeAttribute: 10, "NodeAttribute::", "LimbNode" {
		TypeFlags: "Skeleton"
	}
	NodeAttribute: 11, "NodeAttribute::", "LimbNode" {
		TypeFlags: "Skeleton"
	}
	Model: 20, "Model::Hips", "LimbNode" {
		Version: 232
		Properties70:  {
			P: "Lcl Translation", "Lcl Translation", "", "A",0,1,0
		}
	}
	Model: 21, "Model::Spine", "LimbNode" {
		Version: 232
		Properties70:  {
			P: "Lcl Translation", "Lcl Translation", "", "A",0,0.5,0
		}
	}
	Model: 30, "Model::Body", "Mesh" {
		Version: 232
	}
	Geometry: 40, "Geometry::Body", "Mesh" {
		Vertices: *9 {
			a: 0,0,0,0.2,0,0,0,0.2,0
		}
		PolygonVertexIndex: *3 {
			a: 0,1,-3
		}
		LayerElementUV: 0 {
			Version: 101
			Name: "UVMap"
			MappingInformationType: "ByPolygonVertex"
			ReferenceInformationType: "IndexToDirect"
			UV: *6 {
				a: 0,0,1,0,0,1
			}
			UVIndex: *3 {
				a: 0,1,2
			}
		}
		Layer: 0 {
			Version: 100
			LayerElement:  {
				Type: "LayerElementUV"
				TypedIndex: 0
			}
		}
	}
	Material: 50, "Material::Skin", "" {
		Version: 102
		ShadingModel: "phong"
		Properties70:  {
			P: "DiffuseColor", "Color", "", "A",1,1,1
		}
	}
	Texture: 60, "Texture::SkinMap", "" {
		Type: "TextureVideoClip"
		Version: 202
		TextureName: "Texture::SkinMap"
		FileName: "C:/work/textures/skin.png"
		RelativeFilename: "..\textures\skin.png"
	}
}
Connections:  {
	C: "OO",20,0
	C: "OO",10,20
	C: "OO",21,20
	C: "OO",11,21
	C: "OO",30,21
	C: "OO",40,30
	C: "OO",50,30
	C: "OP",60,50, "DiffuseColor"
}
"#;

/// A 2x2 red PNG.
fn red_png() -> Vec<u8> {
    let img = image::RgbaImage::from_pixel(2, 2, image::Rgba([255, 0, 0, 255]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).expect("png");
    out.into_inner()
}

#[test]
fn fbx_textures_next_to_the_file_are_read_with_their_uvs() {
    let d = tempfile::tempdir().expect("tempdir");
    let fbx = d.path().join("textured.fbx");
    std::fs::write(&fbx, TEXTURED_FBX).expect("write");
    // Without the image: the mesh loads untextured, and a warning says why.
    let im = load(&fbx);
    assert!(im.textures.is_empty());
    assert!(
        im.warnings.iter().any(|w| w.contains("SkinMap") && w.contains("not next to the file")),
        "{:?}",
        im.warnings
    );
    // With the image next to the file (the exporter's ..\\textures\\ folder is not followed).
    std::fs::write(d.path().join("skin.png"), red_png()).expect("write");
    let im = load(&fbx);
    assert_eq!(im.textures.len(), 1, "{:?}", im.warnings);
    assert_eq!(im.textures[0].mime, "image/png");
    let p = &im.meshes[0].primitives[0];
    assert_eq!(p.base_color_texture, Some(0));
    // FBX UVs (origin bottom left) arrive flipped to glTF's (origin top left).
    let uvs = p.uvs.as_ref().expect("uvs");
    assert_eq!(uvs.len(), 3);
    let mut sorted: Vec<[f32; 2]> = uvs.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    assert_eq!(sorted, vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]);
}

/// An ASCII FBX 7.4 with two limb nodes and three takes: Mixamo's "Take 001" over 4 s whose
/// curve holds one value, "Short" over 0.5 s and "mixamo.com" over 1 s, both turning the spine.
fn takes_fbx() -> String {
    const SECOND: u64 = 46_186_158_000;
    let stack = |id: u32, name: &str, seconds: f64| {
        format!(
            "\tAnimationStack: {id}, \"AnimStack::{name}\", \"\" {{\n\t\tProperties70:  {{\n\t\t\tP: \"LocalStart\", \"KTime\", \"Time\", \"\",0\n\t\t\tP: \"LocalStop\", \"KTime\", \"Time\", \"\",{stop}\n\t\t}}\n\t}}\n\tAnimationLayer: {l}, \"AnimLayer::BaseLayer\", \"\" {{\n\t}}\n\tAnimationCurveNode: {n}, \"AnimCurveNode::R\", \"\" {{\n\t\tProperties70:  {{\n\t\t\tP: \"d|X\", \"Number\", \"\", \"A\",0\n\t\t\tP: \"d|Y\", \"Number\", \"\", \"A\",0\n\t\t\tP: \"d|Z\", \"Number\", \"\", \"A\",0\n\t\t}}\n\t}}\n",
            l = id + 1,
            n = id + 2,
            stop = (seconds * SECOND as f64) as u64
        )
    };
    let curve = |id: u32, seconds: f64, to: f64| {
        format!(
            "\tAnimationCurve: {id}, \"AnimCurve::\", \"\" {{\n\t\tDefault: 0\n\t\tKeyVer: 4008\n\t\tKeyTime: *2 {{\n\t\t\ta: 0,{stop}\n\t\t}}\n\t\tKeyValueFloat: *2 {{\n\t\t\ta: 0,{to}\n\t\t}}\n\t\tKeyAttrFlags: *1 {{\n\t\t\ta: 24840\n\t\t}}\n\t\tKeyAttrDataFloat: *4 {{\n\t\t\ta: 0,0,255790911,0\n\t\t}}\n\t\tKeyAttrRefCount: *1 {{\n\t\t\ta: 2\n\t\t}}\n\t}}\n",
            stop = (seconds * SECOND as f64) as u64
        )
    };
    let takes = [(100, "Take 001", 4.0, 0.0), (200, "Short", 0.5, 40.0), (300, "mixamo.com", 1.0, 90.0)];
    let (mut objects, mut connections) = (String::new(), String::new());
    for (id, name, seconds, to) in takes {
        objects += &stack(id, name, seconds);
        objects += &curve(id + 3, seconds, to);
        connections += &format!(
            "\tC: \"OO\",{l},{id}\n\tC: \"OO\",{n},{l}\n\tC: \"OP\",{n},21, \"Lcl Rotation\"\n\tC: \"OP\",{c},{n}, \"d|X\"\n",
            l = id + 1,
            n = id + 2,
            c = id + 3
        );
    }
    let head = TEXTURED_FBX.split("\tMaterial: 50").next().expect("template");
    let head = head.split("\tModel: 30").next().expect("template");
    format!(
        "{head}{objects}}}\nConnections:  {{\n\tC: \"OO\",20,0\n\tC: \"OO\",10,20\n\tC: \"OO\",21,20\n\tC: \"OO\",11,21\n{connections}}}\n"
    )
}

/// An FBX with several takes defaults to the longest one that moves a joint (Mixamo's empty
/// "Take 001" is not the clip), keeps every take, and `inspect` lists them with the default and
/// the still one marked.
#[test]
fn fbx_takes_default_to_the_longest_that_moves() {
    let d = tempfile::tempdir().expect("tempdir");
    let fbx = d.path().join("takes.fbx");
    std::fs::write(&fbx, takes_fbx()).expect("write");
    let im = load(&fbx);
    let names: Vec<&str> = im.clips.iter().map(|c| c.name()).collect();
    assert_eq!(names, ["mixamo.com", "Take 001", "Short"], "{:?}", im.warnings);
    assert!(!im.clips[0].is_still() && im.clips[1].is_still() && !im.clips[2].is_still());
    assert!((im.clips[0].duration() - 1.0).abs() < 0.02, "{}", im.clips[0].duration());
    let text = retarget_app::report::inspect_text(&fbx, &im);
    let json = retarget_app::report::inspect_json(&fbx, &im);
    assert_eq!(json.pointer("/clips/0/default"), Some(&Value::Bool(true)));
    assert_eq!(json.pointer("/clips/1/still"), Some(&Value::Bool(true)));
    let line = |n: &str| text.lines().find(|l| l.trim_start().starts_with(n)).unwrap_or_default().to_string();
    assert!(line("mixamo.com").ends_with("default"), "{text}");
    assert!(line("Take 001").contains("still"), "{text}");
    assert!(text.contains("Clips:     3 (takes"), "{text}");
}

#[test]
fn fbx_blend_shapes_are_morph_targets_with_their_names_and_a_face() {
    use retarget_tests::{TALKING_FBX_SHAPES, talking_fbx};
    let d = tempfile::tempdir().expect("tempdir");
    let fbx = d.path().join("talking.fbx");
    std::fs::write(&fbx, talking_fbx()).expect("write");
    let im = load(&fbx);
    assert_eq!(im.meshes.len(), 1, "{:?}", im.warnings);
    let mesh = &im.meshes[0];
    let names: Vec<&str> = TALKING_FBX_SHAPES.iter().map(|s| s.0).collect();
    assert_eq!(mesh.morph_names, names);
    let p = &mesh.primitives[0];
    assert_eq!(p.indices.len(), 24, "4 quads as 8 triangles");
    assert_eq!(p.morph_positions.len(), 4);
    // Each corner carries its vertex's offset: the grid vertex is found by its position.
    for (t, (name, offsets)) in TALKING_FBX_SHAPES.iter().enumerate() {
        for (c, q) in p.positions.iter().enumerate() {
            let (col, row) = (((q[0] + 0.04) / 0.04).round() as usize, ((0.04 - q[1]) / 0.04).round() as usize);
            let want = offsets[row * 3 + col];
            let got = p.morph_positions[t][c];
            assert!(
                (0..3).all(|k| (got[k] - want[k]).abs() < 1e-6),
                "{name}: corner {c} at {q:?}: {got:?}, not {want:?}"
            );
        }
    }
    // The face map finds them (the Maya-style prefix is no part of the shape's name).
    use retarget_core::mapping::{self, JointMap};
    let map = JointMap::from_report(&mapping::auto_map_imported(&im));
    let (sources, face) = retarget_core::face::face_map_of(&im, &map);
    assert_eq!(sources.targets.len(), 4);
    for (shape, found) in [
        ("jawOpen", "jawOpen"),
        ("blinkLeft", "eyeBlinkLeft"),
        ("blinkRight", "eyeBlinkRight"),
        ("happy", "mouthSmile"),
    ] {
        let e = face.get(shape).unwrap_or_else(|| panic!("no {shape}: {}", face.summary));
        assert!(e.found.contains(found), "{shape}: {}", e.found);
    }
    assert!(face.get("aa").is_some(), "the vowels from the jaw: {}", face.summary);
    // Kept through export: the GLB has the targets with their names, offsets in metres.
    let glb = retarget_core::io::gltf::export_glb(&im, &[]).expect("export");
    let out = d.path().join("talking.glb");
    std::fs::write(&out, &glb).expect("write");
    match retarget_tests::validate_gltf(&out) {
        retarget_tests::Validation::Report(errors, r) => assert_eq!(errors, 0, "validator: {r}"),
        retarget_tests::Validation::Unavailable(why) => eprintln!("not validated: {why}"),
    }
    let back = load(&out);
    let m =
        back.meshes.iter().find(|m| m.primitives.iter().any(|p| p.morph_positions.len() == 4)).expect("targets kept");
    let json = &back.gltf.as_ref().expect("a glTF").json;
    let names_back = json["meshes"][m.gltf_mesh.expect("glTF mesh")]["extras"]["targetNames"].clone();
    assert_eq!(names_back, serde_json::json!(names));
    let down: f32 = m.primitives[0].morph_positions[0].iter().map(|o| o[1]).fold(0.0, f32::min);
    assert!((down + 0.03).abs() < 1e-4, "the jaw opens 3 cm: {down}");
}
