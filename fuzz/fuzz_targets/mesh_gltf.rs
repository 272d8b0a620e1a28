//! Fuzz target `mesh_gltf`: see fuzz/README.md and [`prism_fuzz::Target::MeshGltf`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::MeshGltf, data));
