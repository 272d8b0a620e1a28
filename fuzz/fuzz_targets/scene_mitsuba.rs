//! Fuzz target `scene_mitsuba`: see fuzz/README.md and [`prism_fuzz::Target::SceneMitsuba`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::SceneMitsuba, data));
