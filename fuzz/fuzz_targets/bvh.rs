//! BVH bytes through the importer, then the automatic mapping of whatever skeleton came out.
#![no_main]

use libfuzzer_sys::fuzz_target;
use retarget_core::io::{self, Format};

fuzz_target!(|data: &[u8]| {
    if let Ok(im) = io::import(data, Some(Format::Bvh), "fuzz", &|_| None) {
        let _ = retarget_core::mapping::auto_map(&im.skeleton);
    }
});
