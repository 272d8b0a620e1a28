//! Fuzz target `volume_dicom`: see fuzz/README.md and [`prism_fuzz::Target::VolumeDicom`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeDicom, data));
