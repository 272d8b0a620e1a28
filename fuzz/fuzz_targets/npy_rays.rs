//! Fuzz target `npy_rays`: see fuzz/README.md and [`prism_fuzz::Target::NpyRays`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::NpyRays, data));
