//! Fuzz target `volume_mhd_header`: see fuzz/README.md and [`prism_fuzz::Target::VolumeMhdHeader`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeMhdHeader, data));
