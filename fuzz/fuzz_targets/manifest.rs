//! Behavior-set manifests: parsed and validated (nothing is read or synthesised).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = retarget_core::behavior::set::parse(data) {
        for c in &m.clips {
            let _ = c.source();
            let _ = c.speed_and_turn();
        }
    }
});
