//! `EXT_meshopt_compression` streams through the glTF importer: the first byte picks the mode,
//! filter and element size, the next two the element count; the rest is the compressed view,
//! decoded into the fallback buffer of a fixed GLB (as positions, or as a triangle's indices),
//! so mutations reach the decoder rather than the document checks.
#![no_main]

use libfuzzer_sys::fuzz_target;
use retarget_core::io::{self, Format};

const EXT: &str = "EXT_meshopt_compression";
/// 36 zero bytes: three positions for the index modes.
const ZEROS: &str = "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA";

fuzz_target!(|data: &[u8]| {
    let [pick, lo, hi, stream @ ..] = data else { return };
    let (mode, filter, stride) = match pick % 8 {
        0 => ("ATTRIBUTES", "NONE", 12),
        1 => ("ATTRIBUTES", "NONE", 16),
        2 => ("ATTRIBUTES", "OCTAHEDRAL", 4),
        3 => ("ATTRIBUTES", "OCTAHEDRAL", 8),
        4 => ("ATTRIBUTES", "QUATERNION", 8),
        5 => ("ATTRIBUTES", "EXPONENTIAL", 12),
        6 => ("TRIANGLES", "NONE", 4),
        _ => ("INDICES", "NONE", 2),
    };
    let n = (usize::from(*lo) | usize::from(*hi) << 8).max(1);
    let count = if mode == "ATTRIBUTES" { n } else { n * 3 };
    let size = count * stride;
    let (accessors, primitive) = if mode == "ATTRIBUTES" {
        // The decoded elements as positions (as many whole vectors as they hold).
        let a = format!(r#"{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]}}"#, (size / 12).max(1));
        (a, r#"{"attributes":{"POSITION":0}}"#.to_string())
    } else {
        let kind = if stride == 4 { 5125 } else { 5123 };
        let a = format!(
            r#"{{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}},{{"bufferView":0,"componentType":{kind},"count":{count},"type":"SCALAR"}}"#
        );
        (a, r#"{"attributes":{"POSITION":0},"indices":1}"#.to_string())
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["{EXT}"],"extensionsRequired":["{EXT}"],"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"name":"root","children":[1]}},{{"name":"mesh","mesh":0}}],
"meshes":[{{"primitives":[{primitive}]}}],"accessors":[{accessors}],
"bufferViews":[{{"buffer":1,"byteLength":{size},"byteStride":{stride},"extensions":{{"{EXT}":{{"buffer":0,"byteLength":{len},"byteStride":{stride},"count":{count},"mode":"{mode}","filter":"{filter}"}}}}}},
{{"buffer":2,"byteLength":36}}],
"buffers":[{{"byteLength":{len}}},{{"byteLength":{size},"extensions":{{"{EXT}":{{"fallback":true}}}}}},{{"byteLength":36,"uri":"{ZEROS}"}}]}}"#,
        len = stream.len()
    );
    let Ok(glb) = io::gltf::glb(json.into_bytes(), stream.to_vec()) else { return };
    let _ = io::import(&glb, Some(Format::Glb), "fuzz", &|_| None);
});
