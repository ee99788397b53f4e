//! Draco bitstreams (`KHR_draco_mesh_compression`) through the glTF importer: the fuzzed bytes
//! are the compressed view of one primitive, in a fixed GLB whose accessors allow up to 65 536
//! points and as many triangles, so mutations reach the decoder rather than the document checks.
#![no_main]

use libfuzzer_sys::fuzz_target;
use retarget_core::io::{self, Format};

const EXT: &str = "KHR_draco_mesh_compression";

fuzz_target!(|data: &[u8]| {
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["{EXT}"],"extensionsRequired":["{EXT}"],"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"name":"root","children":[1]}},{{"name":"mesh","mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2}},"indices":3,
"extensions":{{"{EXT}":{{"bufferView":0,"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2}}}}}}}}]}}],
"accessors":[{{"componentType":5126,"count":65536,"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]}},
{{"componentType":5126,"count":65536,"type":"VEC3"}},{{"componentType":5126,"count":65536,"type":"VEC2"}},
{{"componentType":5125,"count":196608,"type":"SCALAR"}}],
"bufferViews":[{{"buffer":0,"byteLength":{len}}}],"buffers":[{{"byteLength":{len}}}]}}"#,
        len = data.len()
    );
    let Ok(glb) = io::gltf::glb(json.into_bytes(), data.to_vec()) else { return };
    let _ = io::import(&glb, Some(Format::Glb), "fuzz", &|_| None);
});
