//! One frame as it goes over the socket: a binary WebSocket message holding a JSON header
//! (what was rendered, how, and its statistics) and the compressed image, so the two can
//! never be separated or reordered:
//!
//! ```text
//! u32 little-endian: header length N | N bytes of UTF-8 JSON | image bytes (JPEG or PNG)
//! ```

use axum::body::Bytes;
use serde_json::Value;

/// A finished frame, shared by every client (behind an `Arc`).
#[derive(Debug)]
pub struct Frame {
    /// Sequence number over the server's life.
    pub seq: u64,
    /// The header JSON (see the README's protocol section for its fields).
    pub header: Value,
    /// The whole binary message, built once and shared by every socket without copying.
    pub message: Bytes,
}

impl Frame {
    pub fn new(seq: u64, mut header: Value, image: &[u8]) -> Frame {
        header["seq"] = seq.into();
        Frame { seq, message: pack(&header, image).into(), header }
    }
}

/// Header and image in one binary message.
pub fn pack(header: &Value, image: &[u8]) -> Vec<u8> {
    let h = header.to_string();
    let mut m = Vec::with_capacity(4 + h.len() + image.len());
    m.extend_from_slice(&(h.len() as u32).to_le_bytes());
    m.extend_from_slice(h.as_bytes());
    m.extend_from_slice(image);
    m
}

/// The header and image of a binary message (for tests and headless clients).
pub fn unpack(message: &[u8]) -> Option<(Value, &[u8])> {
    let n = u32::from_le_bytes(message.get(..4)?.try_into().ok()?) as usize;
    let header = serde_json::from_slice(message.get(4..4usize.checked_add(n)?)?).ok()?;
    Some((header, &message[4 + n..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_and_unpack_agree_and_truncation_is_refused() {
        let f = Frame::new(7, serde_json::json!({"kind": "frame"}), b"IMAGE");
        let (h, img) = unpack(&f.message).unwrap();
        assert_eq!(h["seq"], 7);
        assert_eq!(img, b"IMAGE");
        assert!(unpack(&f.message[..6]).is_none());
        assert!(unpack(&[255, 255, 255, 255, b'{']).is_none());
    }
}
