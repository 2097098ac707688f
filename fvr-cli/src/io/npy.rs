//! NumPy `.npy` reader and `f32` writer.
//!
//! Follows the format of `numpy.lib.format` (NEP 1): magic `\x93NUMPY`, version 1.0 (u16 header
//! length), 2.0 or 3.0 (u32 header length; 3.0 allows UTF-8 text), a Python dict literal with
//! `descr`, `fortran_order` and `shape`, then the samples.
//!
//! In (reading): shape `(nz, ny, nx)`, `(ny, nx)` or `(nx,)` (missing leading axes are size 1,
//! extra leading axes must be size 1); dtypes `i1 u1 b1 i2 u2 i4 u4 i8 u8 f2 f4 f8` in either
//! byte order. Fortran order is transposed to C order, not refused. A whole-file gzip wrapper is
//! accepted. Out: a [`Volume`] with unit spacing (NPY carries none).

use super::input::{is_gzip, Input};
use super::sample::{Endian, SampleType};
use super::{atomic, quote, reorder, Format, Layout, LoadOptions, Volume};
use std::io::{self, Write};
use std::path::Path;

const MAGIC: &[u8] = b"\x93NUMPY";
/// NumPy itself refuses headers over 10 000 bytes unless told otherwise; a generous bound still
/// keeps a hostile length from costing anything.
const MAX_HEADER_LEN: usize = 1 << 20;

pub(super) fn read(bytes: &[u8], opts: &LoadOptions) -> Result<Volume, String> {
    let mut input = Input::new(bytes, is_gzip(bytes));
    let pre = input.prefix(12)?;
    if !pre.starts_with(MAGIC) {
        return Err("not an NPY file (no \\x93NUMPY magic)".into());
    }
    let (major, minor) = (pre.get(6).copied(), pre.get(7).copied());
    let len_size = match major {
        Some(1) => 2,
        Some(2 | 3) => 4,
        Some(v) => {
            return Err(format!(
                "NPY version {v}.{} is not supported (1.0, 2.0 and 3.0 are)",
                minor.unwrap_or(0)
            ))
        }
        None => return Err("truncated NPY preamble".into()),
    };
    let start = 8 + len_size;
    let header_len = match pre.get(8..start) {
        Some(&[a, b]) => u16::from_le_bytes([a, b]) as usize,
        Some(&[a, b, c, d]) => u32::from_le_bytes([a, b, c, d]) as usize,
        _ => return Err("truncated NPY preamble".into()),
    };
    if header_len > MAX_HEADER_LEN {
        return Err(format!(
            "header length {header_len} is absurd (the limit is {MAX_HEADER_LEN})"
        ));
    }
    let data_start = start + header_len;
    let head = input.prefix(data_start)?;
    let Some(text) = head.get(start..data_start) else {
        return Err(format!(
            "truncated: the header should be {header_len} bytes but the file ends after {}",
            head.len().saturating_sub(start)
        ));
    };
    let text = std::str::from_utf8(text).map_err(|_| "header is not UTF-8 text".to_string())?;
    let header = parse_header(text)?;
    let (ty, endian) = parse_descr(&header.descr)?;
    let [nz, ny, nx] = shape_to_3d(&header.shape)?;
    let layout = Layout::new([nx, ny, nz], ty, opts.max_bytes)?;
    let end = layout.end(data_start)?;
    let all = input.upto(end, "what the header declares")?;
    let data = layout.decode(all.get(data_start..).unwrap_or(&[]), endian)?;
    let data = if header.fortran_order {
        // Fortran order stores the first axis (z) fastest.
        reorder(data, [nz, ny, nx], [2, 1, 0])
    } else {
        data
    };
    Ok(Volume {
        dims: [nx, ny, nz],
        spacing: [1.0; 3],
        data,
        format: Format::Npy,
        dtype: ty.name(),
    })
}

struct Header {
    descr: String,
    fortran_order: bool,
    shape: Vec<u64>,
}

/// `descr` as NumPy writes it: byte-order char, kind char, item size.
fn parse_descr(d: &str) -> Result<(SampleType, Endian), String> {
    let bad = || {
        format!(
            "dtype {} is not supported (want e.g. '<f4', '<i2', '|u1')",
            quote(d)
        )
    };
    let mut chars = d.chars();
    let order = chars.next().ok_or_else(bad)?;
    let ty = match chars.as_str() {
        "i1" => SampleType::I8,
        // bool is stored as one byte 0/1
        "u1" | "b1" => SampleType::U8,
        "i2" => SampleType::I16,
        "u2" => SampleType::U16,
        "i4" => SampleType::I32,
        "u4" => SampleType::U32,
        "i8" => SampleType::I64,
        "u8" => SampleType::U64,
        "f2" => SampleType::F16,
        "f4" => SampleType::F32,
        "f8" => SampleType::F64,
        _ => return Err(bad()),
    };
    let endian = match order {
        '<' => Endian::Little,
        '>' => Endian::Big,
        '=' if cfg!(target_endian = "big") => Endian::Big,
        '=' => Endian::Little,
        // '|' means "byte order not applicable", which only a one-byte type can claim.
        '|' if ty.size() == 1 => Endian::Little,
        _ => return Err(bad()),
    };
    Ok((ty, endian))
}

/// C-order shape to `(nz, ny, nx)`: pads missing leading axes and drops extra size-1 ones.
fn shape_to_3d(shape: &[u64]) -> Result<[usize; 3], String> {
    let shown = || {
        let s: Vec<String> = shape.iter().map(u64::to_string).collect();
        format!("({})", s.join(", "))
    };
    let mut s = shape;
    while s.len() > 3 && s[0] == 1 {
        s = &s[1..];
    }
    if s.is_empty() || s.len() > 3 {
        return Err(format!(
            "shape {} is not a volume (need 1 to 3 axes, or extra leading axes of size 1)",
            shown()
        ));
    }
    let mut out = [1usize; 3];
    for (o, &v) in out[3 - s.len()..].iter_mut().zip(s) {
        *o = usize::try_from(v).map_err(|_| format!("shape {} is too large", shown()))?;
    }
    Ok(out)
}

fn parse_header(text: &str) -> Result<Header, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    let Value::Dict(entries) = p.value(0)? else {
        return Err("header is not a Python dict".into());
    };
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    for (k, v) in entries {
        match (k.as_str(), v) {
            ("descr", Value::Str(s)) => descr = Some(s),
            ("descr", _) => return Err("structured or nested dtypes are not supported".into()),
            ("fortran_order", Value::Bool(b)) => fortran = Some(b),
            ("shape", Value::Tuple(items)) => {
                let dims = items
                    .into_iter()
                    .map(|v| match v {
                        Value::Int(n) => u64::try_from(n).ok(),
                        _ => None,
                    })
                    .collect::<Option<Vec<u64>>>()
                    .ok_or("shape must be a tuple of non-negative integers")?;
                shape = Some(dims);
            }
            ("fortran_order" | "shape", _) => {
                return Err(format!("header field {} has the wrong type", quote(&k)))
            }
            // NumPy writes exactly three keys; extra ones cannot change how the data is laid out.
            _ => {}
        }
    }
    Ok(Header {
        descr: descr.ok_or("header has no 'descr'")?,
        fortran_order: fortran.ok_or("header has no 'fortran_order'")?,
        shape: shape.ok_or("header has no 'shape'")?,
    })
}

/// The subset of Python literals an NPY header uses.
enum Value {
    Str(String),
    Int(i64),
    Bool(bool),
    Tuple(Vec<Value>),
    Dict(Vec<(String, Value)>),
    /// Lists and `None`: parsed so that a structured dtype gets a clear message, never used.
    Other,
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

/// Nesting deeper than this is no NPY header; the bound keeps hostile input off the stack.
const MAX_DEPTH: usize = 8;

impl Parser<'_> {
    fn skip_ws(&mut self) {
        while self.s.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_ws();
        self.s.get(self.i).copied()
    }

    fn err(&self, what: &str) -> String {
        format!("cannot parse header at byte {}: {what}", self.i)
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err(&format!("expected '{}'", c as char)))
        }
    }

    fn value(&mut self, depth: usize) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return Err(self.err("nested too deeply"));
        }
        match self.peek() {
            Some(b'{') => {
                self.i += 1;
                let mut entries = Vec::new();
                while self.peek() != Some(b'}') {
                    let Value::Str(key) = self.value(depth + 1)? else {
                        return Err(self.err("dict keys must be strings"));
                    };
                    self.expect(b':')?;
                    entries.push((key, self.value(depth + 1)?));
                    if self.peek() != Some(b'}') {
                        self.expect(b',')?;
                    }
                }
                self.i += 1;
                Ok(Value::Dict(entries))
            }
            Some(open @ (b'(' | b'[')) => {
                let close = if open == b'(' { b')' } else { b']' };
                self.i += 1;
                let mut items = Vec::new();
                while self.peek() != Some(close) {
                    items.push(self.value(depth + 1)?);
                    if self.peek() != Some(close) {
                        self.expect(b',')?;
                    }
                }
                self.i += 1;
                Ok(if open == b'(' {
                    Value::Tuple(items)
                } else {
                    Value::Other
                })
            }
            Some(q @ (b'\'' | b'"')) => {
                self.i += 1;
                let mut out = Vec::new();
                loop {
                    match self.s.get(self.i) {
                        None => return Err(self.err("unterminated string")),
                        Some(&c) if c == q => break,
                        // The escaped character is taken literally; dtype strings never need more.
                        Some(b'\\') => {
                            self.i += 1;
                            out.extend(self.s.get(self.i));
                        }
                        Some(&c) => out.push(c),
                    }
                    self.i += 1;
                }
                self.i += 1;
                // The header was valid UTF-8 and only ASCII bytes were dropped, so nothing is lost.
                Ok(Value::Str(String::from_utf8_lossy(&out).into_owned()))
            }
            Some(c) if c == b'-' || c.is_ascii_digit() => {
                let start = self.i;
                self.i += 1;
                while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
                    self.i += 1;
                }
                let digits = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
                let n = digits
                    .parse::<i64>()
                    .map_err(|_| self.err("integer out of range"))?;
                // Python 2 wrote long integers as `3L`.
                if matches!(self.s.get(self.i), Some(b'L' | b'l')) {
                    self.i += 1;
                }
                Ok(Value::Int(n))
            }
            Some(_) => {
                let rest = &self.s[self.i..];
                let words = [
                    ("True", Value::Bool(true)),
                    ("False", Value::Bool(false)),
                    ("None", Value::Other),
                ];
                for (word, v) in words {
                    if rest.starts_with(word.as_bytes()) {
                        self.i += word.len();
                        return Ok(v);
                    }
                }
                Err(self.err("unexpected character"))
            }
            None => Err(self.err("unexpected end")),
        }
    }
}

/// Writes `data` as a little-endian `float32` C-order `.npy` (version 1.0) of the given shape,
/// e.g. `(H, W)` or `(H, W, 3)`. The file appears only once complete.
pub fn write_npy_f32(path: &Path, shape: &[usize], data: &[f32]) -> io::Result<()> {
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| invalid("shape overflows"))?;
    if count != data.len() {
        return Err(invalid(&format!(
            "shape {shape:?} holds {count} values but {} were given",
            data.len()
        )));
    }
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let comma = if shape.len() == 1 { "," } else { "" };
    let mut header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}{comma}), }}",
        dims.join(", ")
    );
    // NumPy pads with spaces so that the data starts at a multiple of 64 bytes, then '\n'.
    let unpadded = MAGIC.len() + 2 + 2 + header.len() + 1;
    header.extend(std::iter::repeat_n(
        ' ',
        unpadded.next_multiple_of(64) - unpadded,
    ));
    header.push('\n');
    let header_len = u16::try_from(header.len()).map_err(|_| invalid("shape too long"))?;
    atomic::write_atomic(path, |w| {
        w.write_all(MAGIC)?;
        w.write_all(&[1, 0])?;
        w.write_all(&header_len.to_le_bytes())?;
        w.write_all(header.as_bytes())?;
        for v in data {
            w.write_all(&v.to_le_bytes())?;
        }
        Ok(())
    })
}

fn invalid(msg: &str) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg.to_string())
}

#[cfg(test)]
mod tests {
    use super::super::load_bytes;
    use super::super::test_util::scratch;
    use super::*;

    fn npy(major: u8, header: &str, data: &[u8]) -> Vec<u8> {
        let mut v = MAGIC.to_vec();
        v.extend([major, 0]);
        if major == 1 {
            v.extend((header.len() as u16).to_le_bytes());
        } else {
            v.extend((header.len() as u32).to_le_bytes());
        }
        v.extend(header.as_bytes());
        v.extend(data);
        v
    }

    fn load(b: &[u8]) -> Result<Volume, String> {
        load_bytes(b, Format::Npy, &LoadOptions::default()).map_err(|e| e.to_string())
    }

    #[test]
    fn versions_and_byte_orders() {
        let be: Vec<u8> = (0..24).flat_map(|i| (i as i16 - 5).to_be_bytes()).collect();
        let le: Vec<u8> = (0..24)
            .flat_map(|i| (i as f64 * 0.5).to_le_bytes())
            .collect();
        for major in [1, 2, 3] {
            let h = "{'descr': '>i2', 'fortran_order': False, 'shape': (2, 3, 4), }\n";
            let v = load(&npy(major, h, &be)).unwrap();
            assert_eq!(v.dims, [4, 3, 2]);
            assert_eq!(v.dtype, "int16");
            assert_eq!(v.data[0], -5.0);
            assert_eq!(v.data[23], 18.0);
        }
        let h = "{\"descr\":\"<f8\",\"fortran_order\":False,\"shape\":(24,)}";
        let v = load(&npy(1, h, &le)).unwrap();
        assert_eq!((v.dims, v.data[3], v.dtype), ([24, 1, 1], 1.5, "float64"));
        let h = "{'descr': '|u1', 'fortran_order': False, 'shape': (1, 1, 2L, 3L), }";
        let v = load(&npy(1, h, &[1, 2, 3, 4, 5, 6])).unwrap();
        assert_eq!((v.dims, v.data[5]), ([3, 2, 1], 6.0));
    }

    #[test]
    fn fortran_order_is_transposed() {
        // a[z][y][x] = 100z + 10y + x, shape (2,3,4), written in Fortran order (z fastest).
        let mut bytes = Vec::new();
        for x in 0..4 {
            for y in 0..3 {
                for z in 0..2 {
                    bytes.extend(((100 * z + 10 * y + x) as f32).to_le_bytes());
                }
            }
        }
        let h = "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3, 4), }";
        let v = load(&npy(1, h, &bytes)).unwrap();
        assert_eq!(v.dims, [4, 3, 2]);
        for (i, &val) in v.data.iter().enumerate() {
            let (x, y, z) = (i % 4, i / 4 % 3, i / 12);
            assert_eq!(val, (100 * z + 10 * y + x) as f32);
        }
    }

    #[test]
    fn hostile_headers_are_errors() {
        let d = [0u8; 8];
        let cases: &[(&[u8], &str)] = &[
            (b"\x93NUMP", "magic"),
            (b"PK\x03\x04", "magic"),
            (b"\x93NUMPY\x09\x00", "version 9.0"),
            (b"\x93NUMPY\x01\x00\xff", "truncated NPY preamble"),
            (b"\x93NUMPY\x02\x00\xff\xff\xff\xff{", "absurd"),
            (b"\x93NUMPY\x01\x00\x40\x00{'descr'", "truncated"),
        ];
        for (b, want) in cases {
            let e = load(b).unwrap_err();
            assert!(e.contains(want), "{e}");
        }
        let bad = [
            ("{'descr': '<c8', 'fortran_order': False, 'shape': (2,), }", "dtype"),
            ("{'descr': '|i2', 'fortran_order': False, 'shape': (2,), }", "dtype"),
            ("{'descr': [('a','<f4')], 'fortran_order': False, 'shape': (2,)}", "structured"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (-2,), }", "non-negative"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (0, 2), }", "zero"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (), }", "not a volume"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (2,2,2,2), }", "not a volume"),
            ("{'descr': '<f4', 'shape': (2,), }", "fortran_order"),
            ("{'descr': '<f4', 'fortran_order': 0, 'shape': (2,), }", "wrong type"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999,)}", "range"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 4294967296)}", "too large"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000, 1000)}", "over the limit"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (3,)", "parse"),
            ("((((((((((((((((((((((((((((((", "nested too deeply"),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }", "but the data has 8 bytes"),
        ];
        for (h, want) in bad {
            let e = load(&npy(1, h, &d)).unwrap_err();
            assert!(e.starts_with("NPY data: ") && e.contains(want), "{h}: {e}");
        }
        let mut b = npy(
            1,
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }",
            &d,
        );
        b[12] = 0xff;
        assert!(load(&b).unwrap_err().contains("not UTF-8"));
        let mut nan = npy(
            1,
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }",
            &d,
        );
        let n = nan.len();
        nan[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = load(&nan).unwrap_err();
        assert!(
            e.contains("1 samples are NaN or infinite") && e.contains("index 1"),
            "{e}"
        );
    }

    #[test]
    fn writer_output_reads_back() {
        let dir = scratch("npy");
        let p = dir.join("img.npy");
        let data: Vec<f32> = (0..2 * 3 * 3).map(|i| i as f32 * 0.25).collect();
        write_npy_f32(&p, &[2, 3, 3], &data).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(bytes[8] as usize + 10, 128); // data 64-byte aligned
        let v = load(&bytes).unwrap();
        assert_eq!((v.dims, v.data), ([3, 3, 2], data.clone()));
        assert!(write_npy_f32(&p, &[4, 4], &data).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
