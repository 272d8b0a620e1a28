//! Fuzz target `mesh_glb`: see fuzz/README.md and [`prism_fuzz::Target::MeshGlb`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::MeshGlb, data));
