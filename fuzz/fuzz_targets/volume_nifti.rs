//! Fuzz target `volume_nifti`: see fuzz/README.md and [`prism_fuzz::Target::VolumeNifti`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeNifti, data));
