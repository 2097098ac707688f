//! Stored sample types and the one place where bytes of any type and byte order become `f32`.
//!
//! In: a byte slice, a [`SampleType`] and an [`Endian`]. Out: one `f32` per sample. Every reader
//! (NPY, NRRD, NIfTI, MRC, raw) decodes its data through [`decode`], so endianness handling and
//! the integer/float conversions exist exactly once.

use std::fmt;
use std::str::FromStr;

/// Byte order of multi-byte samples in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Endian {
    Little,
    Big,
}

/// A sample type as stored in a file. All of them are converted to `f32` on load.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleType {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    /// IEEE half precision (NPY `<f2`, MRC mode 12).
    F16,
    F32,
    F64,
}

impl SampleType {
    /// Bytes per sample.
    pub fn size(self) -> usize {
        match self {
            SampleType::I8 | SampleType::U8 => 1,
            SampleType::I16 | SampleType::U16 | SampleType::F16 => 2,
            SampleType::I32 | SampleType::U32 | SampleType::F32 => 4,
            SampleType::I64 | SampleType::U64 | SampleType::F64 => 8,
        }
    }

    /// NumPy-style name, used for [`crate::io::Volume::dtype`] and in messages.
    pub fn name(self) -> &'static str {
        match self {
            SampleType::I8 => "int8",
            SampleType::U8 => "uint8",
            SampleType::I16 => "int16",
            SampleType::U16 => "uint16",
            SampleType::I32 => "int32",
            SampleType::U32 => "uint32",
            SampleType::I64 => "int64",
            SampleType::U64 => "uint64",
            SampleType::F16 => "float16",
            SampleType::F32 => "float32",
            SampleType::F64 => "float64",
        }
    }
}

impl fmt::Display for SampleType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SampleType {
    type Err = String;

    /// Accepts the NumPy names (`int16`, `float32`, ...) and the short Rust-like ones
    /// (`i16`, `f32`, `u8`, ...), so a command line can take either.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = match s.to_ascii_lowercase().as_str() {
            "int8" | "i8" => SampleType::I8,
            "uint8" | "u8" => SampleType::U8,
            "int16" | "i16" => SampleType::I16,
            "uint16" | "u16" => SampleType::U16,
            "int32" | "i32" => SampleType::I32,
            "uint32" | "u32" => SampleType::U32,
            "int64" | "i64" => SampleType::I64,
            "uint64" | "u64" => SampleType::U64,
            "float16" | "f16" => SampleType::F16,
            "float32" | "f32" | "float" => SampleType::F32,
            "float64" | "f64" | "double" => SampleType::F64,
            _ => {
                return Err(format!(
                    "unknown sample type {}; expected one of int8, uint8, int16, uint16, \
                     int32, uint32, int64, uint64, float16, float32, float64",
                    super::quote(s)
                ))
            }
        };
        Ok(t)
    }
}

/// Decodes `bytes` (a whole number of samples; any remainder is ignored) into `f32`.
///
/// Integers wider than 24 bits and `f64` lose precision in `f32`; that is the documented price
/// of a single in-memory type. Out-of-range `f64` becomes ±inf, which the shared finiteness
/// check after decoding then reports.
pub fn decode(bytes: &[u8], ty: SampleType, endian: Endian) -> Vec<f32> {
    match ty {
        SampleType::I8 => bytes.iter().map(|&b| b as i8 as f32).collect(),
        SampleType::U8 => bytes.iter().map(|&b| b as f32).collect(),
        SampleType::I16 => conv(bytes, endian, |b| i16::from_le_bytes(b) as f32),
        SampleType::U16 => conv(bytes, endian, |b| u16::from_le_bytes(b) as f32),
        SampleType::I32 => conv(bytes, endian, |b| i32::from_le_bytes(b) as f32),
        SampleType::U32 => conv(bytes, endian, |b| u32::from_le_bytes(b) as f32),
        SampleType::I64 => conv(bytes, endian, |b| i64::from_le_bytes(b) as f32),
        SampleType::U64 => conv(bytes, endian, |b| u64::from_le_bytes(b) as f32),
        SampleType::F16 => conv(bytes, endian, |b| f16_to_f32(u16::from_le_bytes(b))),
        SampleType::F32 => conv(bytes, endian, f32::from_le_bytes),
        SampleType::F64 => conv(bytes, endian, |b| f64::from_le_bytes(b) as f32),
    }
}

/// Fixed-offset scalar fields of a binary header (NIfTI, MRC) in a known byte order.
///
/// Callers check the header length before reading fields, so an offset past the end is a
/// programming error, not a property of the file.
pub struct Fields<'a> {
    pub bytes: &'a [u8],
    pub endian: Endian,
}

impl Fields<'_> {
    fn array<const N: usize>(&self, at: usize) -> [u8; N] {
        le_array(&self.bytes[at..at + N], self.endian)
    }
    pub fn i16(&self, at: usize) -> i16 {
        i16::from_le_bytes(self.array(at))
    }
    pub fn i32(&self, at: usize) -> i32 {
        i32::from_le_bytes(self.array(at))
    }
    pub fn f32(&self, at: usize) -> f32 {
        f32::from_le_bytes(self.array(at))
    }
}

/// An `f32` header field as the `f64` its writer meant: the shortest decimal that reads back as
/// the same `f32` (so a pixdim of `0.7f32` becomes 0.7, not 0.699999988079071).
pub fn widen(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(v as f64)
}

/// Every conversion is written for little-endian bytes; big-endian input is byte-reversed first,
/// so each type needs one conversion and not two. `c` must hold exactly `N` bytes.
fn le_array<const N: usize>(c: &[u8], endian: Endian) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(c);
    if endian == Endian::Big {
        a.reverse();
    }
    a
}

fn conv<const N: usize>(bytes: &[u8], endian: Endian, f: impl Fn([u8; N]) -> f32) -> Vec<f32> {
    bytes
        .chunks_exact(N)
        .map(|c| f(le_array(c, endian)))
        .collect()
}

/// IEEE 754 binary16 to binary32, exact for every input (subnormals, inf and NaN included).
fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h as u32) & 0x8000) << 16;
    let exp = ((h >> 10) & 0x1f) as u32;
    let mant = (h & 0x3ff) as u32;
    let bits = match (exp, mant) {
        (0, 0) => sign,
        // Subnormal half: value = mant * 2^-24, a normal f32, so the product is exact.
        (0, m) => {
            let v = m as f32 * 2f32.powi(-24);
            return if sign != 0 { -v } else { v };
        }
        (0x1f, m) => sign | 0x7f80_0000 | (m << 13),
        (e, m) => sign | ((e + 127 - 15) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_byte_orders_decode_the_same_value() {
        let le = (-1234i16).to_le_bytes();
        let be = (-1234i16).to_be_bytes();
        assert_eq!(decode(&le, SampleType::I16, Endian::Little), vec![-1234.0]);
        assert_eq!(decode(&be, SampleType::I16, Endian::Big), vec![-1234.0]);
        let be = 3.5f64.to_be_bytes();
        assert_eq!(decode(&be, SampleType::F64, Endian::Big), vec![3.5]);
        let le = 4_000_000_000u32.to_le_bytes();
        assert_eq!(decode(&le, SampleType::U32, Endian::Little), vec![4.0e9]);
        assert_eq!(decode(&[0xff], SampleType::I8, Endian::Big), vec![-1.0]);
        assert_eq!(decode(&[0xff], SampleType::U8, Endian::Big), vec![255.0]);
    }

    #[test]
    fn widen_keeps_the_decimal_the_writer_meant() {
        assert_eq!(widen(0.7), 0.7);
        assert_eq!(widen(0.9570312), 0.9570312);
        assert_eq!(widen(1.0e-30), 1.0e-30);
        assert!(widen(f32::NAN).is_nan());
        assert_eq!(widen(f32::INFINITY), f64::INFINITY);
    }

    #[test]
    fn half_precision_special_values() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x7bff), 65504.0);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(f16_to_f32(0x8001), -(2f32.powi(-24)));
        assert_eq!(f16_to_f32(0x03ff), 1023.0 * 2f32.powi(-24));
        assert_eq!(f16_to_f32(0x7c00), f32::INFINITY);
        assert!(f16_to_f32(0x7e00).is_nan());
        assert_eq!(f16_to_f32(0x8000).to_bits(), 0x8000_0000);
    }

    #[test]
    fn type_names_round_trip() {
        for t in [
            SampleType::I8,
            SampleType::U8,
            SampleType::I16,
            SampleType::U16,
            SampleType::I32,
            SampleType::U32,
            SampleType::I64,
            SampleType::U64,
            SampleType::F16,
            SampleType::F32,
            SampleType::F64,
        ] {
            assert_eq!(t.name().parse::<SampleType>(), Ok(t));
        }
        assert!("complex".parse::<SampleType>().is_err());
    }
}
