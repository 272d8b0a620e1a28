//! Fuzz target `mesh_obj`: see fuzz/README.md and [`prism_fuzz::Target::MeshObj`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::MeshObj, data));
