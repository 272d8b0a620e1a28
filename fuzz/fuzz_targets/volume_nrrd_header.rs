//! Fuzz target `volume_nrrd_header`: see fuzz/README.md and [`prism_fuzz::Target::VolumeNrrdHeader`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeNrrdHeader, data));
