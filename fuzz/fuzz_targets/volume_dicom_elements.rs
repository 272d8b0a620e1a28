//! Fuzz target `volume_dicom_elements`: see fuzz/README.md and [`prism_fuzz::Target::VolumeDicomElements`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeDicomElements, data));
