//! BML scripts: parsed and scheduled (clip lengths stand in for a behavior set).
#![no_main]

use libfuzzer_sys::fuzz_target;
use retarget_core::behavior::bml;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(script) = bml::parse(text) {
        let _ = bml::schedule(&script, &|k| match k {
            bml::Kind::Animation { name } if name.len() < 8 => Some(2.0),
            bml::Kind::Locomotion { .. } => Some(3.0),
            _ => None,
        });
    }
});
