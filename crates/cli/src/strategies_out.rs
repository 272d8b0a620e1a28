//! `prism render --method bdpt --strategies DIR`: each bidirectional strategy's image on
//! disk, and contact sheets that show which strategy finds which light (rows: path length
//! in segments; columns: s, the light vertices, from 0).

use anyhow::{Context, Result};
use prism_core::HdrImage;
use prism_core::image_io::{WriteOptions, write_image};
use prism_trace::bdpt::strategies::StrategyImage;
use std::path::Path;

/// Pixels between the sheet's cells.
const GAP: usize = 4;

pub fn write(dir: &Path, images: &[StrategyImage], opts: &WriteOptions) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    for im in images {
        write_image(&dir.join(format!("s{}_t{}.exr", im.s, im.t)), &im.weighted, opts)?;
        write_image(&dir.join(format!("s{}_t{}_unweighted.exr", im.s, im.t)), &im.unweighted, opts)?;
    }
    if let Some(sheet) = sheet(images, |im| &im.weighted) {
        write_image(&dir.join("strategies.png"), &sheet, opts)?;
    }
    if let Some(sheet) = sheet(images, |im| &im.unweighted) {
        write_image(&dir.join("strategies_unweighted.png"), &sheet, opts)?;
    }
    Ok(())
}

/// The images laid out by path length (row) and s (column).
fn sheet(images: &[StrategyImage], pick: impl Fn(&StrategyImage) -> &HdrImage) -> Option<HdrImage> {
    let first = pick(images.first()?);
    let (w, h) = (first.width, first.height);
    let rows = images.iter().map(|im| im.s + im.t - 1).max()?;
    let cols = rows + 1;
    let (sw, sh) = (cols * w + (cols - 1) * GAP, rows * h + (rows - 1) * GAP);
    let mut out = HdrImage::from_fn(sw, sh, |_, _| prism_core::Rgb::ZERO);
    for im in images {
        let img = pick(im);
        let (cx, cy) = (im.s * (w + GAP), (im.s + im.t - 2) * (h + GAP));
        for y in 0..h {
            for x in 0..w {
                out.pixels[(cy + y) * sw + cx + x] = img.get(x, y);
            }
        }
    }
    Some(out)
}
