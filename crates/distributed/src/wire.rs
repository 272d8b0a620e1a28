//! The bytes a tile's film travels in between ranks: little-endian words, checked on the
//! way in (a short or inconsistent message is an error, not a panic).

use prism_core::{Film, Filter};
use prism_trace::RayStats;
use prism_trace::tiles::TileFilm;

/// Append `tiles` to `out`.
pub fn encode_tiles(tiles: &[TileFilm], out: &mut Vec<u8>) {
    for t in tiles {
        let f = &t.film;
        for v in [t.index as u64, f.x0 as u64, f.y0 as u64, f.width as u64, f.height as u64] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        let s = t.stats;
        for v in [s.primary, s.shadow, s.reflection, s.refraction, s.max_depth as u64] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        let (sum, weight) = f.raw();
        for c in sum.iter().flatten().chain(weight) {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
}

/// Read back what [`encode_tiles`] wrote, for a `full`-sized image filtered by `filter`.
pub fn decode_tiles(mut bytes: &[u8], full: (usize, usize), filter: Filter) -> Result<Vec<TileFilm>, String> {
    let mut tiles = Vec::new();
    let word = |bytes: &mut &[u8]| -> Result<u64, String> {
        let (head, rest) = bytes.split_first_chunk::<8>().ok_or("truncated tile message")?;
        *bytes = rest;
        Ok(u64::from_le_bytes(*head))
    };
    while !bytes.is_empty() {
        let mut h = [0u64; 10];
        for v in &mut h {
            *v = word(&mut bytes)?;
        }
        let [index, x0, y0, w, ht, primary, shadow, reflection, refraction, max_depth] = h;
        let (w, ht) = (w as usize, ht as usize);
        if x0 as usize + w > full.0 || y0 as usize + ht > full.1 {
            return Err(format!("tile {index} lies outside the {}x{} image", full.0, full.1));
        }
        let n = w * ht;
        let floats = n * 4;
        if bytes.len() < floats * 4 {
            return Err("truncated tile film".into());
        }
        let (body, rest) = bytes.split_at(floats * 4);
        bytes = rest;
        let f: Vec<f32> =
            body.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        let sum = f[..3 * n].chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let weight = f[3 * n..].to_vec();
        let mut film = Film::from_raw(w, ht, filter, sum, weight).ok_or("inconsistent tile film")?;
        (film.x0, film.y0, film.full) = (x0 as i64, y0 as i64, full);
        let stats = RayStats { primary, shadow, reflection, refraction, max_depth: max_depth as u32 };
        tiles.push(TileFilm { index: index as usize, film, stats });
    }
    Ok(tiles)
}

/// Little-endian `u32`s, as tile lists and commands travel.
pub fn encode_u32s(v: &[u32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

pub fn decode_u32s(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}
