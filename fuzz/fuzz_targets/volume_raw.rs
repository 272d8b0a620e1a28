//! Fuzz target `volume_raw`: see fuzz/README.md and [`prism_fuzz::Target::VolumeRaw`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeRaw, data));
