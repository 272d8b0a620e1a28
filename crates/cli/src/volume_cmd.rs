//! `prism volume ...`: volume data on the command line.

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use prism_volume::{
    AnyVolume, Classification, Endian, Histogram, PeakOptions, RawHint, ScalarType, Scale, VolumeFormat,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub enum VolumeCommand {
    /// Direct volume rendering (raycast, shear-warp, splat, slices) to an image or a turntable of images.
    Render(crate::volume_render::VolumeRenderArgs),
    /// Dimensions, sample type, spacing, value range and memory of a volume file.
    Info(VolumeFile),
    /// Extract isosurfaces by topologically correct marching cubes and write them as a mesh.
    Iso {
        #[command(flatten)]
        file: VolumeFile,
        /// Isovalue (repeat for several surfaces in one mesh).
        #[arg(long = "level", required = true)]
        levels: Vec<f32>,
        /// .ply, .obj, .gltf or .glb.
        #[arg(short, long, default_value = "iso.ply")]
        output: PathBuf,
        /// Skip the gradient normals.
        #[arg(long)]
        no_normals: bool,
        /// Report triangles, vertices, components, Euler characteristic, genus, watertightness.
        #[arg(long)]
        stats: bool,
    },
    /// Isolines (marching squares, asymptotic decider) on a z-slice, as SVG or drawn over the slice as PNG.
    Isolines {
        #[command(flatten)]
        file: VolumeFile,
        /// Slice index along z (default: the middle).
        #[arg(long)]
        slice: Option<usize>,
        #[arg(long = "level", required = true)]
        levels: Vec<f32>,
        /// .svg or .png.
        #[arg(short, long, default_value = "isolines.svg")]
        output: PathBuf,
    },
    /// Draw the voxel-value histogram (log scale) with its peaks and material boundaries.
    Histogram {
        #[command(flatten)]
        file: VolumeFile,
        #[arg(short, long, default_value = "histogram.png")]
        output: PathBuf,
        #[arg(long, default_value_t = 256)]
        bins: usize,
        /// Linear instead of logarithmic counts.
        #[arg(long)]
        linear: bool,
        #[arg(long, default_value_t = 1024)]
        width: u32,
        #[arg(long, default_value_t = 400)]
        height: u32,
    },
}

/// A volume file and, for headerless raw data, how to read it.
#[derive(Args, Debug)]
pub struct VolumeFile {
    /// .raw (.raw.gz), .nrrd/.nhdr, .mhd/.mha, .nii/.nii.gz, .vtk, .dcm or a folder of DICOM slices.
    pub file: PathBuf,
    #[command(flatten)]
    pub raw: RawArgs,
}

impl VolumeFile {
    pub fn load(&self) -> Result<AnyVolume> {
        self.raw.load(&self.file)
    }
}

/// How to read headerless raw data (ignored by the formats with a header).
#[derive(Args, Debug, Clone)]
pub struct RawArgs {
    /// Raw data: samples along x, y and z, as XxYxZ (default: from a name like NAME_256x256x128_uint8.raw).
    #[arg(long)]
    pub dims: Option<String>,
    /// Raw data: u8, u16, i16 or f32.
    #[arg(long = "type")]
    pub scalar: Option<String>,
    /// Raw data: little or big.
    #[arg(long, default_value = "little")]
    pub endian: String,
    /// Raw data: voxel spacing X,Y,Z.
    #[arg(long)]
    pub spacing: Option<String>,
    /// DICOM: the SeriesInstanceUID to read from a folder of several series
    /// (`prism volume info FOLDER` lists them).
    #[arg(long, value_name = "UID")]
    pub series: Option<String>,
}

impl RawArgs {
    /// The hint these options give the raw reader.
    pub fn hint(&self) -> Result<RawHint> {
        let mut hint = RawHint::default();
        if let Some(d) = &self.dims {
            let v: Vec<usize> = d
                .split(['x', 'X'])
                .map(|s| s.trim().parse())
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("--dims {d}: expected XxYxZ, e.g. 256x256x128"))?;
            if v.len() != 3 {
                bail!("--dims {d}: expected three sizes XxYxZ");
            }
            hint.dims = Some([v[0], v[1], v[2]]);
        }
        if let Some(t) = &self.scalar {
            hint.scalar = Some(
                ScalarType::from_name(t)
                    .ok_or_else(|| anyhow::anyhow!("--type {t}: expected u8, u16, i16 or f32"))?,
            );
        }
        hint.endian = match self.endian.as_str() {
            "little" => Endian::Little,
            "big" => Endian::Big,
            e => bail!("--endian {e}: expected little or big"),
        };
        if let Some(s) = &self.spacing {
            let v: Vec<f32> = s
                .split(',')
                .map(|x| x.trim().parse())
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("--spacing {s}: expected X,Y,Z"))?;
            if v.len() != 3 || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                bail!("--spacing {s}: expected three positive numbers X,Y,Z");
            }
            hint.spacing = Some(prism_core::Vec3::new(v[0], v[1], v[2]));
        }
        if let Some(uid) = &self.series {
            let ok =
                !uid.is_empty() && uid.len() <= 64 && uid.chars().all(|c| c.is_ascii_digit() || c == '.');
            if !ok {
                bail!("--series {uid}: a SeriesInstanceUID is digits and dots, at most 64 characters");
            }
            hint.series = Some(uid.clone());
        }
        Ok(hint)
    }

    /// Loads `file` with these hints.
    pub fn load(&self, file: &Path) -> Result<AnyVolume> {
        Ok(prism_volume::load_volume(file, &self.hint()?)?)
    }
}

pub fn run(cmd: VolumeCommand) -> Result<()> {
    match cmd {
        VolumeCommand::Render(args) => crate::volume_render::run(args)?,
        VolumeCommand::Iso { file, levels, output, no_normals, stats } => {
            if levels.iter().any(|l| !l.is_finite()) {
                bail!("--level must be finite");
            }
            let v = file.load()?;
            let t = Instant::now();
            let opts = prism_volume::iso::IsoOptions { normals: !no_normals, ..Default::default() };
            let iso = prism_volume::iso::extract_any(&v, &levels, &opts)?;
            let secs = t.elapsed().as_secs_f64();
            prism_scene::mesh_io::write_mesh_file(&output, &iso.mesh)?;
            println!(
                "{}: {} triangles, {} vertices in {:.3} s -> {}",
                file.file.display(),
                iso.stats.triangles,
                iso.stats.vertices,
                secs,
                output.display()
            );
            if stats {
                let topo = iso.mesh.topology();
                println!(
                    "  area {:.6}, components {}, Euler characteristic {}, genus {}, watertight {} ({} boundary edges, {} non-manifold)",
                    iso.mesh.area(),
                    topo.components,
                    topo.euler,
                    topo.genus().map_or("n/a (open)".into(), |g| g.to_string()),
                    if topo.watertight() { "yes" } else { "no" },
                    topo.boundary_edges,
                    topo.bad_edges
                );
                println!(
                    "  active cubes {}, ambiguous faces resolved in {} cubes, interior tests {}",
                    iso.stats.active_cubes, iso.stats.ambiguous_cubes, iso.stats.interior_tests
                );
            }
        }
        VolumeCommand::Isolines { file, slice, levels, output } => {
            if levels.iter().any(|l| !l.is_finite()) {
                bail!("--level must be finite");
            }
            let ext = crate::scene_arg::extension(&output);
            if ext != "svg" && ext != "png" {
                bail!("{}: isolines are written as .svg or .png, not .{ext}", output.display());
            }
            let v = file.load()?;
            let z = slice.unwrap_or(v.dims()[2] / 2);
            if z >= v.dims()[2] {
                bail!("--slice {z}: the volume has {} slices", v.dims()[2]);
            }
            let field = prism_volume::iso::Field2::z_slice_any(&v, z)?;
            let lines = prism_volume::iso::isolines(&field, &levels);
            let opts = prism_volume::iso::PlotOptions::default();
            match crate::scene_arg::extension(&output).as_str() {
                "svg" => prism_volume::iso::write_svg(&output, &field, &lines, &opts)?,
                "png" => prism_volume::iso::write_png(&output, &field, &lines, &opts)?,
                e => bail!("{}: isolines are written as .svg or .png, not .{e}", output.display()),
            }
            for l in &lines {
                let closed = l.polylines.iter().filter(|p| p.closed).count();
                println!("  level {}: {} polylines ({closed} closed)", l.value, l.polylines.len());
            }
            println!("wrote {}", output.display());
        }
        VolumeCommand::Info(f) => {
            let hint = f.raw.hint()?;
            let format = prism_volume::detect_format(&f.file, &hint)?;
            if matches!(format, VolumeFormat::Dicom | VolumeFormat::DicomSeries) {
                let series = prism_volume::formats::dicom::list_dicom_series(&f.file)?;
                println!("DICOM {}: {} series", f.file.display(), series.len());
                for s in &series {
                    println!("  {}", s.line());
                }
                if series.len() > 1 && f.raw.series.is_none() {
                    println!("choose one with --series UID");
                    return Ok(());
                }
            }
            let t = Instant::now();
            let v = f.load()?;
            let secs = t.elapsed().as_secs_f64();
            let d = v.dims();
            let (lo, hi) = v.value_range();
            println!("volume {}", f.file.display());
            println!("  dims: {} x {} x {} ({} voxels)", d[0], d[1], d[2], d[0] * d[1] * d[2]);
            println!("  type: {:?}", v.scalar_type());
            println!("  spacing: {:?}", v.spacing().to_array());
            println!("  value range: {lo} .. {hi}");
            println!("  memory: {}", if v.is_mapped() { "memory-mapped" } else { "in memory" });
            println!("  loaded in {secs:.3} s");
        }
        VolumeCommand::Histogram { file, output, bins, linear, width, height } => {
            if bins == 0 || bins > 1 << 20 {
                bail!("--bins {bins}: must be between 1 and 1048576");
            }
            if crate::scene_arg::extension(&output) != "png" {
                bail!("{}: the histogram is drawn as a .png", output.display());
            }
            let v = file.load()?;
            let h = Histogram::new(&v, bins).with_scale(if linear { Scale::Linear } else { Scale::Log });
            let opts = PeakOptions::default();
            let peaks = h.peaks(&opts);
            let classes = Classification::automatic(&h, &opts);
            h.draw_png_with(&output, width, height, &classes, &opts)?;
            println!("{}: {} peaks", file.file.display(), peaks.len());
            for p in &peaks {
                println!("  peak at {} ({} voxels)", p.value, p.count);
            }
            for m in &classes.materials {
                println!("  {:<14} {} .. {}", m.name, m.min, m.max);
            }
            println!("wrote {}", output.display());
        }
    }
    Ok(())
}
