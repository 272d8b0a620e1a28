//! Fuzz target `volume_vtk`: see fuzz/README.md and [`prism_fuzz::Target::VolumeVtk`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::VolumeVtk, data));
