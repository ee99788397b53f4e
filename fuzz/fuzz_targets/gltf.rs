//! glTF JSON, GLB, VRM and VRMA bytes through the importer (external resources are never
//! resolved), then the automatic mapping.
#![no_main]

use libfuzzer_sys::fuzz_target;
use retarget_core::io::{self, Format};

fuzz_target!(|data: &[u8]| {
    let hint = if data.starts_with(b"glTF") { Format::Glb } else { Format::Gltf };
    if let Ok(im) = io::import(data, Some(hint), "fuzz", &|_| None) {
        let _ = retarget_core::mapping::auto_map(&im.skeleton);
    }
});
