//! Mitsuba's binary grid files (`.vol`), which its `gridvolume` plugin reads.
//!
//! The layout (Mitsuba's documentation of `gridvolume`): the bytes `VOL` and version 3; an
//! encoding (1: 32-bit floats, the only one Mitsuba 3 writes); the x, y and z resolutions
//! and the channel count, as little-endian 32-bit integers; a bounding box of six floats
//! (min x, y, z, max x, y, z); then the values, channels fastest, then x, y, z. The sizes
//! are checked against the file's length before anything is allocated for the values.

use std::path::Path;

/// A `.vol` file's grid.
#[derive(Clone, Debug)]
pub struct VolFile {
    pub dims: [u32; 3],
    pub channels: u32,
    /// The box the file says the grid fills (used with `use_grid_bbox`).
    pub bbox_min: [f32; 3],
    pub bbox_max: [f32; 3],
    /// `dims` x `channels` values, channels fastest.
    pub values: Vec<f32>,
}

const HEADER: usize = 48;

/// Read a `.vol` file; the error names what is wrong with it.
pub fn read_vol(path: &Path) -> Result<VolFile, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse_vol(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// Parse the bytes of a `.vol` file.
pub fn parse_vol(b: &[u8]) -> Result<VolFile, String> {
    if b.len() < HEADER {
        return Err(format!("{} bytes is too short for a .vol header ({HEADER})", b.len()));
    }
    if &b[0..3] != b"VOL" {
        return Err("not a Mitsuba .vol grid (it does not start with VOL)".into());
    }
    if b[3] != 3 {
        return Err(format!(".vol version {} is not supported (3)", b[3]));
    }
    let int = |at: usize| i32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]);
    let float = |at: usize| f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]);
    let encoding = int(4);
    if encoding != 1 {
        return Err(format!(".vol encoding {encoding} is not supported (1, 32-bit floats)"));
    }
    let (x, y, z, c) = (int(8), int(12), int(16), int(20));
    if x < 1 || y < 1 || z < 1 || c < 1 {
        return Err(format!("the resolution {x} x {y} x {z} with {c} channels is not positive"));
    }
    let count = [x, y, z, c].iter().try_fold(1u64, |a, &v| a.checked_mul(v as u64));
    let want = count.and_then(|n| n.checked_mul(4)).and_then(|n| n.checked_add(HEADER as u64));
    if want != Some(b.len() as u64) {
        return Err(format!(
            "a {x} x {y} x {z} grid of {c} channels needs {} bytes, the file has {}",
            want.map_or_else(|| "too many".to_string(), |n| n.to_string()),
            b.len()
        ));
    }
    let bbox_min = [float(24), float(28), float(32)];
    let bbox_max = [float(36), float(40), float(44)];
    let values = b[HEADER..].chunks_exact(4).map(|q| f32::from_le_bytes([q[0], q[1], q[2], q[3]])).collect();
    Ok(VolFile { dims: [x as u32, y as u32, z as u32], channels: c as u32, bbox_min, bbox_max, values })
}

#[cfg(test)]
pub(crate) fn write_vol(dims: [u32; 3], channels: u32, values: &[f32]) -> Vec<u8> {
    let mut b = b"VOL\x03".to_vec();
    for v in [1, dims[0], dims[1], dims[2], channels] {
        b.extend_from_slice(&(v as i32).to_le_bytes());
    }
    for v in [0.0f32, 0.0, 0.0, 1.0, 1.0, 1.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_grid_reads_back() {
        let v: Vec<f32> = (0..24).map(|i| i as f32).collect();
        let g = parse_vol(&write_vol([2, 3, 4], 1, &v)).unwrap();
        assert_eq!(g.dims, [2, 3, 4]);
        assert_eq!(g.values, v);
        assert_eq!(g.bbox_max, [1.0; 3]);
    }

    #[test]
    fn lying_headers_are_refused_before_allocation() {
        let mut b = write_vol([2, 2, 2], 1, &[0.0; 8]);
        assert!(parse_vol(&b[..b.len() - 1]).unwrap_err().contains("needs 80 bytes, the file has 79"));
        b[8..12].copy_from_slice(&i32::MAX.to_le_bytes());
        b[12..16].copy_from_slice(&i32::MAX.to_le_bytes());
        assert!(parse_vol(&b).unwrap_err().contains("needs"));
        assert!(parse_vol(b"VOX\x03").unwrap_err().contains("too short"));
        let mut b = write_vol([1, 1, 1], 1, &[0.0]);
        b[4] = 3;
        assert!(parse_vol(&b).unwrap_err().contains("encoding 3"));
        b[0] = b'X';
        assert!(parse_vol(&b).unwrap_err().contains("VOL"));
    }
}
