//! Fuzz target `glb`: see `irrgrad_cli::fuzzing::glb` (also replayed by crates/irrgrad-cli/tests/fuzz_smoke.rs).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = irrgrad_cli::fuzzing::glb(data);
});
