//! Fuzz target `mesh_ply`: see fuzz/README.md and [`prism_fuzz::Target::MeshPly`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| prism_fuzz::check(prism_fuzz::Target::MeshPly, data));
