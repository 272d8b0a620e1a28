//! Fuzz target `volume_mhd`: see fuzz/README.md and [`prism_fuzz::Target::VolumeMhd`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeMhd, data));
