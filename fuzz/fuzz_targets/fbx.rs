//! FBX bytes (binary or ASCII) through the importer, then the automatic mapping.
#![no_main]

use libfuzzer_sys::fuzz_target;
use retarget_core::io::{self, Format};

fuzz_target!(|data: &[u8]| {
    // Fuzzed bytes that do not start like FBX are sniffed as another format or refused; give
    // the FBX parser the header so mutations reach it.
    let mut bytes = Vec::with_capacity(data.len() + 23);
    if !data.starts_with(b"Kaydara FBX Binary") && !data.starts_with(b"; FBX") {
        bytes.extend_from_slice(b"Kaydara FBX Binary  \x00\x1a\x00");
    }
    bytes.extend_from_slice(data);
    if let Ok(im) = io::import(&bytes, Some(Format::Fbx), "fuzz", &|_| None) {
        let _ = retarget_core::mapping::auto_map(&im.skeleton);
    }
});
