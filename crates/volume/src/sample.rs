//! Sample types of voxels and the byte order they are stored in.

use std::fmt;

use crate::volume::{AnyVolume, Volume};

/// The sample types a [`Volume`] can hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ScalarType {
    U8,
    U16,
    I16,
    F32,
}

impl ScalarType {
    /// Every supported type, smallest first.
    pub const ALL: [ScalarType; 4] = [ScalarType::U8, ScalarType::U16, ScalarType::I16, ScalarType::F32];

    /// Bytes per sample.
    pub const fn size(self) -> usize {
        match self {
            ScalarType::U8 => 1,
            ScalarType::U16 | ScalarType::I16 => 2,
            ScalarType::F32 => 4,
        }
    }

    /// The name used in raw file names (`engine_256x256x128_uint8.raw`): `uint8`, `uint16`,
    /// `int16` or `float32`.
    pub const fn name(self) -> &'static str {
        match self {
            ScalarType::U8 => "uint8",
            ScalarType::U16 => "uint16",
            ScalarType::I16 => "int16",
            ScalarType::F32 => "float32",
        }
    }

    /// Parses a raw-file-name type (`uint8`, `uint16`, `int16`, `float32` or `float`),
    /// ignoring ASCII case.
    pub fn from_name(name: &str) -> Option<ScalarType> {
        match name.to_ascii_lowercase().as_str() {
            "uint8" | "u8" => Some(ScalarType::U8),
            "uint16" | "u16" => Some(ScalarType::U16),
            "int16" | "i16" => Some(ScalarType::I16),
            "float32" | "float" | "f32" => Some(ScalarType::F32),
            _ => None,
        }
    }

    /// True for the integer types.
    pub const fn is_integer(self) -> bool {
        !matches!(self, ScalarType::F32)
    }
}

impl fmt::Display for ScalarType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Byte order of multi-byte samples in a file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Endian {
    #[default]
    Little,
    Big,
}

impl Endian {
    /// The byte order of this machine.
    pub const NATIVE: Endian = if cfg!(target_endian = "little") { Endian::Little } else { Endian::Big };

    pub fn is_native(self) -> bool {
        self == Endian::NATIVE
    }
}

impl fmt::Display for Endian {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Endian::Little => "little-endian",
            Endian::Big => "big-endian",
        })
    }
}

/// A borrowed view of a volume's samples, whatever their type.
#[derive(Clone, Copy, Debug)]
pub enum VoxelSlice<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
    I16(&'a [i16]),
    F32(&'a [f32]),
}

impl VoxelSlice<'_> {
    pub fn len(&self) -> usize {
        match self {
            VoxelSlice::U8(s) => s.len(),
            VoxelSlice::U16(s) => s.len(),
            VoxelSlice::I16(s) => s.len(),
            VoxelSlice::F32(s) => s.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn scalar_type(&self) -> ScalarType {
        match self {
            VoxelSlice::U8(_) => ScalarType::U8,
            VoxelSlice::U16(_) => ScalarType::U16,
            VoxelSlice::I16(_) => ScalarType::I16,
            VoxelSlice::F32(_) => ScalarType::F32,
        }
    }
}

/// A voxel sample type: `u8`, `u16`, `i16` or `f32`.
///
/// Samples are plain old data (so they can be borrowed straight from a memory-mapped file)
/// and convert to `f32` for interpolation, gradients and histograms.
pub trait Sample: bytemuck::Pod + PartialOrd + fmt::Debug + Send + Sync + 'static {
    const TYPE: ScalarType;
    /// The sample as a float (exact for every supported type).
    fn to_f32(self) -> f32;
    /// The sample with its bytes reversed (for files of the other byte order).
    fn swap_bytes(self) -> Self;
    /// Parses one sample written as text (ASCII encodings). Integer types also accept a
    /// decimal with no fractional part (`12.0`), within range.
    fn parse_text(s: &str) -> Option<Self>;
    /// Wraps a volume of this type in [`AnyVolume`].
    fn into_any(v: Volume<Self>) -> AnyVolume;
    /// Views a slice of this type as a [`VoxelSlice`].
    fn voxels(s: &[Self]) -> VoxelSlice<'_>;
}

macro_rules! integer_sample {
    ($t:ty, $kind:ident) => {
        impl Sample for $t {
            const TYPE: ScalarType = ScalarType::$kind;
            #[inline]
            fn to_f32(self) -> f32 {
                self as f32
            }
            #[inline]
            fn swap_bytes(self) -> Self {
                <$t>::swap_bytes(self)
            }
            fn parse_text(s: &str) -> Option<Self> {
                if let Ok(v) = s.parse::<$t>() {
                    return Some(v);
                }
                let f: f64 = s.parse().ok()?;
                (f.fract() == 0.0 && f >= <$t>::MIN as f64 && f <= <$t>::MAX as f64).then_some(f as $t)
            }
            fn into_any(v: Volume<Self>) -> AnyVolume {
                AnyVolume::$kind(v)
            }
            fn voxels(s: &[Self]) -> VoxelSlice<'_> {
                VoxelSlice::$kind(s)
            }
        }
    };
}

integer_sample!(u8, U8);
integer_sample!(u16, U16);
integer_sample!(i16, I16);

impl Sample for f32 {
    const TYPE: ScalarType = ScalarType::F32;
    #[inline]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline]
    fn swap_bytes(self) -> Self {
        f32::from_bits(self.to_bits().swap_bytes())
    }
    fn parse_text(s: &str) -> Option<Self> {
        s.parse().ok()
    }
    fn into_any(v: Volume<Self>) -> AnyVolume {
        AnyVolume::F32(v)
    }
    fn voxels(s: &[Self]) -> VoxelSlice<'_> {
        VoxelSlice::F32(s)
    }
}

/// Runs `$body` with the type alias `$T` bound to the Rust type of a [`ScalarType`].
macro_rules! with_sample_type {
    ($scalar:expr, $T:ident => $body:expr) => {
        match $scalar {
            $crate::sample::ScalarType::U8 => {
                type $T = u8;
                $body
            }
            $crate::sample::ScalarType::U16 => {
                type $T = u16;
                $body
            }
            $crate::sample::ScalarType::I16 => {
                type $T = i16;
                $body
            }
            $crate::sample::ScalarType::F32 => {
                type $T = f32;
                $body
            }
        }
    };
}
pub(crate) use with_sample_type;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for t in ScalarType::ALL {
            assert_eq!(ScalarType::from_name(t.name()), Some(t));
        }
        assert_eq!(ScalarType::from_name("FLOAT"), Some(ScalarType::F32));
        assert_eq!(ScalarType::from_name("int8"), None);
    }

    #[test]
    fn text_parsing_checks_range() {
        assert_eq!(u8::parse_text("255"), Some(255));
        assert_eq!(u8::parse_text("256"), None);
        assert_eq!(u8::parse_text("12.0"), Some(12));
        assert_eq!(u8::parse_text("12.5"), None);
        assert_eq!(i16::parse_text("-32768"), Some(-32768));
        assert_eq!(f32::parse_text("1e3"), Some(1000.0));
        assert_eq!(f32::parse_text("zork"), None);
    }

    #[test]
    fn swapping_twice_is_identity() {
        assert_eq!(0x1234u16.swap_bytes(), 0x3412);
        let f = 1.5f32;
        assert_eq!(Sample::swap_bytes(Sample::swap_bytes(f)), f);
    }
}
