//! Prism's fuzzing harness: one [`Target`] per input format, each calling the library entry
//! points that `prism info`, `prism render`, `prism volume` and `prism view` call.
//!
//! The fuzz targets in `fuzz_targets/` are one line each: [`check`] with their target. The
//! stable test `crates/cli/tests/fuzz_corpus.rs` compiles this same file (by path) and
//! replays `fuzz/corpus/` and `fuzz/crashes-fixed/` through [`check`], so CI keeps every
//! case without nightly or libFuzzer.
//!
//! [`check`] panics (a finding) when a reader panics, or refuses an input with a message that
//! is empty, longer than one line, or does not name the file. Allocation and time limits are
//! the fuzzer's (`-malloc_limit_mb`, `-rss_limit_mb`, `-timeout`, see `fuzz/README.md`).

#[path = "folder.rs"]
pub mod folder;
#[path = "structured.rs"]
pub mod structured;

use arbitrary::Unstructured;
use folder::Folder;
use std::path::Path;

/// Every input format, one fuzz target each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    MeshObj,
    MeshPly,
    MeshGltf,
    MeshGlb,
    SceneToml,
    ScenePbrt,
    ScenePbrtTokens,
    SceneMitsuba,
    Image,
    VolumeRaw,
    VolumeNrrd,
    VolumeNrrdHeader,
    VolumeMhd,
    VolumeMhdHeader,
    VolumeNifti,
    VolumeVtk,
    VolumeDicom,
    VolumeDicomElements,
    NpyRays,
    Checkpoint,
    ViewMessage,
}

impl Target {
    pub const ALL: [Target; 21] = [
        Target::MeshObj,
        Target::MeshPly,
        Target::MeshGltf,
        Target::MeshGlb,
        Target::SceneToml,
        Target::ScenePbrt,
        Target::ScenePbrtTokens,
        Target::SceneMitsuba,
        Target::Image,
        Target::VolumeRaw,
        Target::VolumeNrrd,
        Target::VolumeNrrdHeader,
        Target::VolumeMhd,
        Target::VolumeMhdHeader,
        Target::VolumeNifti,
        Target::VolumeVtk,
        Target::VolumeDicom,
        Target::VolumeDicomElements,
        Target::NpyRays,
        Target::Checkpoint,
        Target::ViewMessage,
    ];

    /// The fuzz target's name, also its folder under `fuzz/corpus/`.
    pub fn name(self) -> &'static str {
        match self {
            Target::MeshObj => "mesh_obj",
            Target::MeshPly => "mesh_ply",
            Target::MeshGltf => "mesh_gltf",
            Target::MeshGlb => "mesh_glb",
            Target::SceneToml => "scene_toml",
            Target::ScenePbrt => "scene_pbrt",
            Target::ScenePbrtTokens => "scene_pbrt_tokens",
            Target::SceneMitsuba => "scene_mitsuba",
            Target::Image => "image",
            Target::VolumeRaw => "volume_raw",
            Target::VolumeNrrd => "volume_nrrd",
            Target::VolumeNrrdHeader => "volume_nrrd_header",
            Target::VolumeMhd => "volume_mhd",
            Target::VolumeMhdHeader => "volume_mhd_header",
            Target::VolumeNifti => "volume_nifti",
            Target::VolumeVtk => "volume_vtk",
            Target::VolumeDicom => "volume_dicom",
            Target::VolumeDicomElements => "volume_dicom_elements",
            Target::NpyRays => "npy_rays",
            Target::Checkpoint => "checkpoint",
            Target::ViewMessage => "view_message",
        }
    }

    pub fn from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The main file's default name and the extensions an input may rename it to.
    fn main_file(self) -> (&'static str, &'static [&'static str]) {
        match self {
            Target::MeshObj => ("model.obj", &["obj"]),
            Target::MeshPly => ("model.ply", &["ply", "ply.gz"]),
            Target::MeshGltf => ("model.gltf", &["gltf"]),
            Target::MeshGlb => ("model.glb", &["glb"]),
            Target::SceneToml => ("scene.toml", &["toml"]),
            Target::ScenePbrt => ("scene.pbrt", &["pbrt"]),
            Target::SceneMitsuba => ("scene.xml", &["xml"]),
            Target::Image => ("image.png", &["png", "jpg", "jpeg", "tga", "hdr", "exr", "pfm"]),
            Target::VolumeRaw => ("volume_8x8x8_uint8.raw", &["raw", "raw.gz", "bin", "dat"]),
            Target::VolumeNrrd => ("volume.nrrd", &["nrrd", "nhdr"]),
            Target::VolumeMhd => ("volume.mhd", &["mhd", "mha"]),
            Target::VolumeNifti => ("volume.nii", &["nii", "nii.gz"]),
            Target::VolumeVtk => ("volume.vtk", &["vtk"]),
            Target::VolumeDicom => ("slice.dcm", &["dcm", "dicom", "ima"]),
            Target::NpyRays => ("rays.npy", &["npy"]),
            Target::Checkpoint => ("render.ckpt", &["ckpt"]),
            Target::ScenePbrtTokens
            | Target::VolumeNrrdHeader
            | Target::VolumeMhdHeader
            | Target::VolumeDicomElements
            | Target::ViewMessage => ("input", &[]),
        }
    }
}

/// What a reader said about an input: `Ok`, or its one-line refusal.
pub type Outcome = Result<(), String>;

/// Run `data` through `target`'s entry point, and panic if the reader panicked or refused the
/// input with a message that is empty, more than one line, or does not name the file.
pub fn check(target: Target, data: &[u8]) {
    let Some((outcome, names)) = run(target, data) else { return };
    if let Err(msg) = outcome {
        assert!(!msg.trim().is_empty(), "{}: empty error message", target.name());
        assert!(
            !msg.contains('\n') && !msg.contains('\r'),
            "{}: error is not one line: {msg:?}",
            target.name()
        );
        if let Some(names) = names {
            assert!(
                names.iter().any(|n| msg.contains(n.as_str())),
                "{}: error names none of {names:?}: {msg}",
                target.name()
            );
        }
    }
}

/// Run `data` through `target`: the outcome, and the names of which the error must contain
/// one (the folder or the main file's name; `None` where there is no file). `None` when the
/// input is not one the program could be given at all (a WebSocket text message that is
/// not UTF-8) or the folder cannot be written.
pub fn run(target: Target, data: &[u8]) -> Option<(Outcome, Option<Vec<String>>)> {
    if target == Target::ViewMessage {
        // WebSocket text frames are UTF-8 (the socket library refuses others).
        let text = std::str::from_utf8(data).ok()?;
        return Some((view_message(text), None));
    }
    let folder = match target {
        Target::ScenePbrtTokens
        | Target::VolumeNrrdHeader
        | Target::VolumeMhdHeader
        | Target::VolumeDicomElements => structured_folder(target, data)?,
        Target::Image => {
            let first = folder::split(data).into_iter().next().map(|s| s.bytes).unwrap_or_default();
            Folder::new(data, image_name(first), target.main_file().1).ok()?
        }
        _ => {
            let (main, exts) = target.main_file();
            Folder::new(data, main, exts).ok()?
        }
    };
    let path = folder.main.as_path();
    let outcome = match target {
        Target::MeshObj | Target::MeshPly | Target::MeshGltf | Target::MeshGlb => mesh(path),
        Target::SceneToml => scene(prism_scene::load_scene_file(path)),
        Target::ScenePbrt | Target::ScenePbrtTokens => scene(prism_scene::pbrt::load_pbrt(path)),
        Target::SceneMitsuba => scene(prism_scene::mitsuba_xml::load_mitsuba_xml(path)),
        Target::Image => match prism_core::image_io::read_image(path) {
            Ok(img) => {
                assert_eq!(img.pixels.len(), img.width * img.height, "image size");
                Ok(())
            }
            Err(e) => Err(e.to_string()),
        },
        Target::VolumeRaw
        | Target::VolumeNrrd
        | Target::VolumeNrrdHeader
        | Target::VolumeMhd
        | Target::VolumeMhdHeader
        | Target::VolumeNifti
        | Target::VolumeVtk
        | Target::VolumeDicom
        | Target::VolumeDicomElements => volume(path),
        Target::NpyRays => prism::npy::read_rays(path).map(|_| ()).map_err(|e| format!("{e:#}")),
        Target::Checkpoint => checkpoint(path),
        Target::ViewMessage => unreachable!("handled above"),
    };
    let names = vec![folder.dir.display().to_string(), file_name(&folder.main)];
    Some((outcome, Some(names)))
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// The image's name by its first bytes, as a user would have named it.
fn image_name(bytes: &[u8]) -> &'static str {
    if bytes.starts_with(b"\x89PNG") {
        "image.png"
    } else if bytes.starts_with(&[0xFF, 0xD8]) {
        "image.jpg"
    } else if bytes.starts_with(&[0x76, 0x2F, 0x31, 0x01]) {
        "image.exr"
    } else if bytes.starts_with(b"#?") {
        "image.hdr"
    } else if bytes.starts_with(b"PF") || bytes.starts_with(b"Pf") {
        "image.pfm"
    } else {
        "image.tga"
    }
}

/// The files of a structure-aware target, made from `data` with `arbitrary`.
fn structured_folder(target: Target, data: &[u8]) -> Option<Folder> {
    let mut u = Unstructured::new(data);
    let files: Vec<(String, Vec<u8>)> = match target {
        Target::ScenePbrtTokens => {
            let main = structured::pbrt_text(&mut u).ok()?;
            let inc = structured::pbrt_text(&mut u).ok()?;
            let ply = u.take_rest().to_vec();
            vec![
                ("scene.pbrt".into(), main.into_bytes()),
                ("inc.pbrt".into(), inc.into_bytes()),
                ("mesh.ply".into(), ply),
            ]
        }
        Target::VolumeNrrdHeader => structured::nrrd_files(&mut u).ok()?,
        Target::VolumeMhdHeader => structured::mhd_files(&mut u).ok()?,
        Target::VolumeDicomElements => {
            let n = u.int_in_range(1..=3u8).ok()?;
            let mut files = Vec::new();
            for i in 0..n {
                files.push((format!("series/s{i}.dcm"), structured::dicom_file(&mut u).ok()?));
            }
            files
        }
        _ => return None,
    };
    let mut folder = Folder::empty().ok()?;
    std::fs::create_dir_all(folder.dir.join("series")).ok()?;
    for (name, bytes) in &files {
        folder.write(name, bytes).ok()?;
    }
    folder.main = match files.as_slice() {
        // Several slices: the folder, read as a series, as `prism volume` reads a folder.
        [(first, _), _, ..] if target == Target::VolumeDicomElements => {
            let _ = first;
            folder.dir.join("series")
        }
        [(first, _), ..] => folder.dir.join(first),
        [] => return None,
    };
    Some(folder)
}

/// `prism render model.obj` and `prism info model.obj`: the mesh, with its materials, or
/// its geometry alone when those fail (as `info` falls back), made into a scene.
fn mesh(path: &Path) -> Outcome {
    let name = path.to_string_lossy().to_ascii_lowercase();
    let imported = match prism_scene::mesh_io::load_mesh_file(path) {
        Ok(m) => m,
        Err(e) => {
            if name.ends_with(".obj") {
                let _ = prism_scene::mesh_io::load_mesh_geometry(path);
            }
            return Err(e.to_string());
        }
    };
    if !imported.mesh.indices.is_empty() {
        let scene = prism_scene::builtin::scene_from_mesh("fuzz", imported);
        let _ = scene.summary();
    }
    Ok(())
}

fn scene(r: prism_scene::Result<prism_scene::Scene>) -> Outcome {
    let scene = r.map_err(|e| e.to_string())?;
    let _ = scene.summary();
    Ok(())
}

/// `prism volume info`: load, then the value range (which reads every sample).
fn volume(path: &Path) -> Outcome {
    let v = prism_volume::load_volume(path, &prism_volume::RawHint::default()).map_err(|e| e.to_string())?;
    let d = v.dims();
    assert!(d.iter().all(|&n| n > 0), "volume with a zero dimension {d:?}");
    let _ = v.value_range();
    Ok(())
}

/// The identity `prism render --resume` compares a checkpoint's with (see [`checkpoint`]);
/// a real one has the render's options too, which the reader only compares.
pub fn checkpoint_identity() -> serde_json::Value {
    serde_json::json!({"scene": "fuzz", "width": CHECKPOINT_SIZE.0, "height": CHECKPOINT_SIZE.1})
}

/// The image size the checkpoint target resumes into.
pub const CHECKPOINT_SIZE: (usize, usize) = (4, 3);

/// `prism render --resume`: a checkpoint for a 4 x 3 render.
fn checkpoint(path: &Path) -> Outcome {
    let (w, h) = CHECKPOINT_SIZE;
    prism::progressive::load(path, &checkpoint_identity(), w, h, prism_core::Filter::default())
        .map(|_| ())
        .map_err(|e| format!("{e:#}"))
}

/// A text message from the viewer's page: parsed and validated as the server does, then
/// applied to the settings.
fn view_message(text: &str) -> Outcome {
    use prism_view::protocol::ClientMessage;
    let msg = ClientMessage::parse(text)?;
    if let ClientMessage::Settings(change) = &msg {
        // What `initial_settings` gives a scene at its defaults.
        let mut s = prism_view::settings::Settings::default();
        let _ = s.apply(change);
    }
    Ok(())
}
