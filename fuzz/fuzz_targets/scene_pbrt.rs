//! Fuzz target `scene_pbrt`: see fuzz/README.md and [`prism_fuzz::Target::ScenePbrt`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::ScenePbrt, data));
