//! Fuzz target `mitsuba_xml`: see `irrgrad::fuzzing::mitsuba_xml` (also replayed by tests/fuzz_smoke.rs).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = irrgrad::fuzzing::mitsuba_xml(data);
});
