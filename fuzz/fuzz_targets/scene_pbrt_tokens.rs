//! Fuzz target `scene_pbrt_tokens`: see fuzz/README.md and [`prism_fuzz::Target::ScenePbrtTokens`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::ScenePbrtTokens, data));
