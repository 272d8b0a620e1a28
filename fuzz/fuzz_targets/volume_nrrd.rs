//! Fuzz target `volume_nrrd`: see fuzz/README.md and [`prism_fuzz::Target::VolumeNrrd`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeNrrd, data));
