//! Fuzz target `scene_toml`: see fuzz/README.md and [`prism_fuzz::Target::SceneToml`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::SceneToml, data));
