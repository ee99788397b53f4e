//! Mapping files (`.map.json`): parsed, then applied to the canonical skeleton.
#![no_main]

use libfuzzer_sys::fuzz_target;
use retarget_core::mapping::MapFile;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(file) = MapFile::from_json(text) {
        let _ = file.apply(&retarget_core::canonical::skeleton());
        let _ = file.to_json();
    }
});
