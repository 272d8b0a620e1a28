//! Fuzz target `view_message`: see fuzz/README.md and [`prism_fuzz::Target::ViewMessage`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::ViewMessage, data));
