//! Output paths checked before any work, so that a long render or solve is not lost to a
//! name its writer would refuse at the end.

use anyhow::{Result, bail};
use prism_core::image_io::WRITE_EXTENSIONS;
use std::path::Path;

use crate::scene_arg::{MESH_EXTENSIONS, extension};

/// The folder `p` goes in exists.
pub fn folder(p: &Path) -> Result<()> {
    if let Some(dir) = p.parent()
        && !dir.as_os_str().is_empty()
        && !dir.is_dir()
    {
        bail!("{}: the folder {} does not exist", p.display(), dir.display());
    }
    Ok(())
}

/// An image the image writer takes, in a folder that exists.
pub fn image(p: &Path) -> Result<()> {
    one_of(p, "image", WRITE_EXTENSIONS)?;
    folder(p)
}

/// A mesh the mesh writer takes, in a folder that exists.
pub fn mesh(p: &Path) -> Result<()> {
    one_of(p, "mesh", MESH_EXTENSIONS)?;
    folder(p)
}

fn one_of(p: &Path, what: &str, supported: &[&str]) -> Result<()> {
    let ext = extension(p);
    if !supported.contains(&ext.as_str()) {
        let list = supported.iter().map(|e| format!(".{e}")).collect::<Vec<_>>().join(", ");
        bail!("{}: unsupported {what} extension \".{ext}\" (supported: {list})", p.display());
    }
    Ok(())
}
