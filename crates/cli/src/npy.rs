//! The NumPy `.npy` files of `../shared/peers/README.md`: RAYS (float32, N x 8: origin,
//! direction, tmin, tmax) and HITS (float64, N x 2: distance or inf, triangle or -1).

use anyhow::{Context, Result, bail};
use prism_core::{Ray, Vec3A};
use std::path::Path;

/// Read a RAYS file.
pub fn read_rays(path: &Path) -> Result<Vec<Ray>> {
    let bytes = std::fs::read(path).with_context(|| format!("{}", path.display()))?;
    let (descr, shape, data) =
        parse(&bytes).with_context(|| format!("{}: not a valid .npy file", path.display()))?;
    if descr != "<f4" || shape.len() != 2 || shape[1] != 8 {
        bail!("{}: RAYS must be float32 (<f4) of shape (N, 8), found {descr:?} {shape:?}", path.display());
    }
    let n = shape[0];
    // A lying shape can make n * 32 overflow: compare without multiplying.
    if data.len() % 32 != 0 || data.len() / 32 != n {
        bail!(
            "{}: header says {n} rays ({} bytes), the file holds {} bytes of data",
            path.display(),
            n.checked_mul(32).map_or_else(|| "more than 2^64".to_string(), |b| b.to_string()),
            data.len()
        );
    }
    let f = |i: usize| f32::from_le_bytes([data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]]);
    let mut rays = Vec::with_capacity(n);
    for r in 0..n {
        let v: [f32; 8] = std::array::from_fn(|k| f(r * 8 + k));
        if v[..7].iter().any(|x| !x.is_finite()) || v[7].is_nan() {
            bail!("{}: ray {r} has a non-finite value {v:?}", path.display());
        }
        let dir = Vec3A::new(v[3], v[4], v[5]);
        if (dir.length() - 1.0).abs() > 1e-3 {
            bail!("{}: ray {r} direction is not normalised (length {})", path.display(), dir.length());
        }
        rays.push(Ray { origin: Vec3A::new(v[0], v[1], v[2]), dir, t_min: v[6], t_max: v[7], time: 0.0 });
    }
    Ok(rays)
}

/// Write a HITS file: per ray `(t, triangle)` or `(inf, -1)` for a miss.
pub fn write_hits(path: &Path, hits: &[Option<(u32, f32)>]) -> Result<()> {
    let mut data = Vec::with_capacity(hits.len() * 16);
    for h in hits {
        let (t, id) = match h {
            Some((id, t)) => (*t as f64, *id as f64),
            None => (f64::INFINITY, -1.0),
        };
        data.extend_from_slice(&t.to_le_bytes());
        data.extend_from_slice(&id.to_le_bytes());
    }
    write(path, "<f8", hits.len(), 2, &data)
}

/// Write a RAYS file.
pub fn write_rays(path: &Path, rays: &[Ray]) -> Result<()> {
    let mut data = Vec::with_capacity(rays.len() * 32);
    for r in rays {
        for v in [r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.t_min, r.t_max.min(1e37)] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    write(path, "<f4", rays.len(), 8, &data)
}

fn write(path: &Path, descr: &str, rows: usize, cols: usize, data: &[u8]) -> Result<()> {
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out.extend_from_slice(data);
    std::fs::write(path, out).with_context(|| format!("{}", path.display()))
}

/// (descr, shape, data) of a version 1.0 C-order .npy.
fn parse(bytes: &[u8]) -> Result<(String, Vec<usize>, &[u8])> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        bail!("missing the \\x93NUMPY magic");
    }
    if bytes[6] != 1 {
        bail!("version {}.{} (only 1.0 is read)", bytes[6], bytes[7]);
    }
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = bytes.get(10..10 + hlen).context("header cut off")?;
    let header = std::str::from_utf8(header).context("header is not text")?;
    let field = |key: &str| -> Result<&str> {
        let i = header.find(&format!("'{key}':")).with_context(|| format!("no '{key}' in the header"))?;
        Ok(header[i + key.len() + 3..].trim_start())
    };
    let descr = field("descr")?.trim_start_matches('\'').split('\'').next().unwrap_or("").to_string();
    if !field("fortran_order")?.starts_with("False") {
        bail!("Fortran-order arrays are not supported");
    }
    let shape_text = field("shape")?;
    let inner = shape_text.strip_prefix('(').and_then(|s| s.split(')').next()).context("bad shape")?;
    let shape = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().with_context(|| format!("bad shape entry {s:?}")))
        .collect::<Result<Vec<_>>>()?;
    Ok((descr, shape, &bytes[10 + hlen..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_and_hits_round_trip_and_bad_files_fail() {
        let dir = prism_core::test_data::scratch_dir("npy");
        let rays = vec![
            Ray::new(Vec3A::new(1.0, 2.0, 3.0), Vec3A::X),
            Ray::new(Vec3A::ZERO, Vec3A::new(0.0, 0.6, 0.8)),
        ];
        let p = dir.join("r.npy");
        write_rays(&p, &rays).unwrap();
        let back = read_rays(&p).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1].dir, rays[1].dir);
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!((10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize) % 64, 0);
        std::fs::write(dir.join("cut.npy"), &bytes[..bytes.len() - 5]).unwrap();
        assert!(read_rays(&dir.join("cut.npy")).unwrap_err().to_string().contains("cut.npy"));
        std::fs::write(dir.join("junk.npy"), b"hello").unwrap();
        assert!(read_rays(&dir.join("junk.npy")).is_err());
        // A shape whose byte count overflows (2^59 + 1 rays of 32 bytes wrap to 32 bytes).
        write(&dir.join("lie.npy"), "<f4", (1 << 59) + 1, 8, &[0; 32]).unwrap();
        let e = read_rays(&dir.join("lie.npy")).unwrap_err().to_string();
        assert!(e.contains("576460752303423489 rays"), "{e}");
        write_hits(&dir.join("h.npy"), &[Some((3, 1.5)), None]).unwrap();
        let h = std::fs::read(dir.join("h.npy")).unwrap();
        assert!(std::str::from_utf8(&h[10..80]).unwrap().contains("'<f8'"));
    }
}
