//! Fuzz target `glb`: see `irrgrad::fuzzing::glb` (also replayed by tests/fuzz_smoke.rs).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = irrgrad::fuzzing::glb(data);
});
