//! NRRD (`.nrrd` with attached data, `.nhdr` with a `data file:`).
//!
//! Follows Teem's "Definition of NRRD File Format" (magics NRRD0001 to NRRD0005). In: a text
//! header of `field: description` lines (field names case-insensitive, `#` comments and
//! `key:=value` pairs skipped, unknown fields ignored), ended by a blank line or, for a
//! detached header, by the end of the file. Interpreted: `dimension`, `type` (every spelling
//! in the spec), `encoding` (raw, gzip, ascii/text/txt, hex; bzip2 and others refused),
//! `endian`, `sizes`, `spacings`, `space directions`, `byte skip` (−1 = data at the end of the
//! file, raw only), `line skip`, and `data file` (one file, relative to the header's folder).
//!
//! Out: a [`Volume`] in NRRD's own axis order, first axis fastest = x, as DESIGN.md §2 says.
//! Spacing is the norm of each axis's space direction, else its `spacings` entry, else 1.0.
//! Data of dimension 1 or 2 gets size-1 axes added; dimension 4 and up is accepted when
//! dropping size-1 axes (leading ones first) leaves three. Orientation (space, origin) is
//! not applied.
//!
//! Line skip counts lines of the data file as stored, before any decompression; byte skip
//! counts bytes after decompression, as Teem does.

use super::input::{is_gzip, Input};
use super::sample::{Endian, SampleType};
use super::{quote, quote_bytes, read_file, Format, Layout, LoadOptions, Volume};
use std::path::Path;

/// Headers are a few KiB even with DWI gradient tables; beyond this the blank line is missing.
const MAX_HEADER_LEN: usize = 1 << 20;
/// Teem's NRRD_DIM_MAX.
const MAX_DIMENSION: usize = 16;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Raw,
    Gzip,
    Ascii,
    Hex,
}

#[derive(Default)]
struct Header {
    dimension: Option<usize>,
    ty: Option<SampleType>,
    encoding: Option<Encoding>,
    endian: Option<Endian>,
    sizes: Option<Vec<usize>>,
    spacings: Option<Vec<f64>>,
    /// One entry per axis; `None` for an axis whose direction is `none`.
    directions: Option<Vec<Option<Vec<f64>>>>,
    byte_skip: Option<i64>,
    line_skip: Option<usize>,
    data_file: Option<String>,
}

pub(super) fn read(bytes: &[u8], opts: &LoadOptions, dir: Option<&Path>) -> Result<Volume, String> {
    let (h, attached) = parse_header(bytes)?;
    let dimension = h.dimension.ok_or("the header has no 'dimension'")?;
    let sizes = h.sizes.as_deref().ok_or("the header has no 'sizes'")?;
    let ty = h.ty.ok_or("the header has no 'type'")?;
    let encoding = h.encoding.ok_or("the header has no 'encoding'")?;
    for (name, n) in [
        ("sizes", Some(sizes.len())),
        ("spacings", h.spacings.as_ref().map(Vec::len)),
        ("space directions", h.directions.as_ref().map(Vec::len)),
    ] {
        if let Some(n) = n.filter(|&n| n != dimension) {
            return Err(format!(
                "'{name}' has {n} entries but the dimension is {dimension}"
            ));
        }
    }
    let endian = match (h.endian, encoding) {
        (Some(e), _) => e,
        (None, Encoding::Ascii) => Endian::Little,
        (None, _) if ty.size() == 1 => Endian::Little,
        (None, _) => return Err(format!("the header has no 'endian', which {ty} data needs")),
    };

    let axes = volume_axes(sizes)?;
    let spacing_of = |axis: usize| {
        let norm = h
            .directions
            .as_ref()
            .and_then(|d| d[axis].as_ref())
            .map(|v| v.iter().map(|c| c * c).sum::<f64>().sqrt());
        let listed = h.spacings.as_ref().map(|s| s[axis].abs());
        [norm, listed]
            .into_iter()
            .flatten()
            .find(|s| s.is_finite() && *s > 0.0)
            .unwrap_or(1.0)
    };
    let dims = axes.map(|a| a.map_or(1, |a| sizes[a]));
    let spacing = axes.map(|a| a.map_or(1.0, spacing_of));
    let layout = Layout::new(dims, ty, opts.max_bytes)?;

    let detached;
    let source: &[u8] = match (&h.data_file, dir) {
        (Some(name), Some(dir)) => {
            let path = dir.join(name);
            detached = read_file(&path, opts.max_bytes)
                .map_err(|e| format!("data file {}: {e}", path.display()))?;
            &detached
        }
        (Some(name), None) => {
            return Err(format!(
                "the data is in a separate file ({}); load the header from disk instead",
                quote(name)
            ))
        }
        (None, _) => attached.ok_or("the header has no blank line ending it and no 'data file'")?,
    };
    let source = skip_lines(source, h.line_skip.unwrap_or(0))?;
    let byte_skip = h.byte_skip.unwrap_or(0);
    if byte_skip == -1 && encoding != Encoding::Raw {
        return Err("'byte skip: -1' is only allowed with raw encoding".into());
    }
    let skip = usize::try_from(byte_skip).unwrap_or(0);

    let data = match encoding {
        Encoding::Raw if byte_skip == -1 => {
            // The data is the last bytes of the file, whatever precedes them.
            let start = source.len().saturating_sub(layout.nbytes);
            layout.decode(&source[start..], endian)?
        }
        Encoding::Raw => layout.decode(after(source, skip)?, endian)?,
        Encoding::Gzip => {
            if !is_gzip(source) {
                return Err("'encoding: gzip' but the data does not start with gzip magic".into());
            }
            let end = layout.end(skip)?;
            let mut input = Input::new(source, true);
            let inflated = input.upto(end, "what the header declares")?;
            layout.decode(after(inflated, skip)?, endian)?
        }
        Encoding::Hex => layout.decode(&unhex(after(source, skip)?, layout.nbytes)?, endian)?,
        Encoding::Ascii => parse_ascii(after(source, skip)?, &layout)?,
    };
    Ok(Volume {
        dims,
        spacing,
        data,
        format: Format::Nrrd,
        dtype: ty.name(),
    })
}

/// Which NRRD axis becomes x, y and z (`None`: an added size-1 axis).
fn volume_axes(sizes: &[usize]) -> Result<[Option<usize>; 3], String> {
    let mut keep: Vec<usize> = (0..sizes.len()).collect();
    while keep.len() > 3 {
        let Some(pos) = keep.iter().position(|&a| sizes[a] == 1) else {
            let s: Vec<String> = sizes.iter().map(usize::to_string).collect();
            return Err(format!(
                "{}-D data of sizes {} is not a scalar volume (more than three axes longer \
                 than 1, e.g. vector components or time)",
                sizes.len(),
                s.join(" ")
            ));
        };
        keep.remove(pos);
    }
    Ok([0, 1, 2].map(|i| keep.get(i).copied()))
}

/// Splits off the header. Returns it and the attached data (after the blank line), if any.
fn parse_header(bytes: &[u8]) -> Result<(Header, Option<&[u8]>), String> {
    let mut lines = Lines { bytes, pos: 0 };
    let magic = lines.next().unwrap_or(b"");
    match magic {
        b"NRRD0001" | b"NRRD0002" | b"NRRD0003" | b"NRRD0004" | b"NRRD0005" => {}
        m if m.starts_with(b"NRRD") => {
            return Err(format!("unsupported NRRD version {}", quote_bytes(m)))
        }
        _ if is_gzip(bytes) => {
            return Err(
                "not a NRRD file (it is gzip-compressed as a whole; NRRD compresses \
                        inside, with 'encoding: gzip')"
                    .into(),
            )
        }
        _ => return Err("not a NRRD file (no NRRD000x magic)".into()),
    }
    let mut h = Header::default();
    let mut line_no = 1;
    loop {
        if lines.pos > MAX_HEADER_LEN {
            return Err(format!(
                "no blank line ends the header within its first {MAX_HEADER_LEN} bytes"
            ));
        }
        let Some(line) = lines.next() else {
            return Ok((h, None));
        };
        line_no += 1;
        if line.is_empty() {
            return Ok((h, Some(&bytes[lines.pos..])));
        }
        if line.starts_with(b"#") {
            continue;
        }
        let field_at = find(line, b": ").or_else(|| line.ends_with(b":").then(|| line.len() - 1));
        let key_at = find(line, b":=");
        let at = match (field_at, key_at) {
            (Some(f), Some(k)) if k < f => continue,
            (None, Some(_)) => continue,
            (Some(f), _) => f,
            (None, None) => {
                return Err(format!(
                    "header line {line_no} is neither 'field: value' nor 'key:=value': {}",
                    quote_bytes(line)
                ))
            }
        };
        let name = text(&line[..at]).map_err(|e| format!("line {line_no}: {e}"))?;
        let desc = line.get(at + 2..).unwrap_or(b"");
        set_field(&mut h, &name.trim().to_ascii_lowercase(), desc)
            .map_err(|e| format!("line {line_no}: {e}"))?;
    }
}

fn text(b: &[u8]) -> Result<&str, String> {
    std::str::from_utf8(b).map_err(|_| "the header is not UTF-8 text".to_string())
}

fn set_field(h: &mut Header, name: &str, desc: &[u8]) -> Result<(), String> {
    fn once<T>(slot: &mut Option<T>, name: &str, v: T) -> Result<(), String> {
        if slot.replace(v).is_some() {
            return Err(format!("field '{name}' appears twice"));
        }
        Ok(())
    }
    let d = || text(desc).map(str::trim);
    match name {
        "dimension" => {
            let n = parse_int(d()?, name)?;
            if !(1..=MAX_DIMENSION as i64).contains(&n) {
                return Err(format!("dimension {n} is not 1 to {MAX_DIMENSION}"));
            }
            once(&mut h.dimension, name, n as usize)
        }
        "type" => once(&mut h.ty, name, parse_type(d()?)?),
        "encoding" => {
            let e = match d()?.to_ascii_lowercase().as_str() {
                "raw" => Encoding::Raw,
                "gz" | "gzip" => Encoding::Gzip,
                "txt" | "text" | "ascii" => Encoding::Ascii,
                "hex" => Encoding::Hex,
                other => return Err(format!("encoding {} is not supported", quote(other))),
            };
            once(&mut h.encoding, name, e)
        }
        "endian" => {
            let e = match d()?.to_ascii_lowercase().as_str() {
                "little" => Endian::Little,
                "big" => Endian::Big,
                other => return Err(format!("endian {} is not little or big", quote(other))),
            };
            once(&mut h.endian, name, e)
        }
        "sizes" => {
            let sizes = d()?
                .split_ascii_whitespace()
                .map(|s| match parse_int(s, name)? {
                    n if n > 0 => usize::try_from(n).map_err(|_| format!("size {n} is too large")),
                    n => Err(format!("size {n} is not positive")),
                })
                .collect::<Result<Vec<_>, _>>()?;
            once(&mut h.sizes, name, sizes)
        }
        "spacings" => {
            let s = d()?
                .split_ascii_whitespace()
                .map(|s| parse_float(s, name))
                .collect::<Result<Vec<_>, _>>()?;
            once(&mut h.spacings, name, s)
        }
        "space directions" => once(&mut h.directions, name, parse_directions(d()?)?),
        "byte skip" | "byteskip" => {
            let n = parse_int(d()?, name)?;
            if n < -1 {
                return Err(format!("byte skip {n} is below -1"));
            }
            once(&mut h.byte_skip, name, n)
        }
        "line skip" | "lineskip" => {
            let n = parse_int(d()?, name)?;
            let n = usize::try_from(n).map_err(|_| format!("line skip {n} is negative"))?;
            once(&mut h.line_skip, name, n)
        }
        "data file" | "datafile" => {
            let f = d()?;
            let words: Vec<&str> = f.split_ascii_whitespace().collect();
            if words.first() == Some(&"LIST") || (words.len() >= 4 && f.contains('%')) {
                return Err(
                    "data spread over several files ('data file: LIST' or a pattern) is not \
                     supported"
                        .into(),
                );
            }
            if f.is_empty() {
                return Err("'data file' is empty".into());
            }
            once(&mut h.data_file, name, f.to_string())
        }
        // Everything else (content, kinds, space, space origin, units, ...) does not change
        // how the samples are read.
        _ => Ok(()),
    }
}

/// Every spelling the spec allows.
fn parse_type(t: &str) -> Result<SampleType, String> {
    let t = t.to_ascii_lowercase();
    Ok(match t.as_str() {
        "signed char" | "int8" | "int8_t" => SampleType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => SampleType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            SampleType::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
            SampleType::U16
        }
        "int" | "signed int" | "int32" | "int32_t" => SampleType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => SampleType::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => SampleType::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => {
            SampleType::U64
        }
        "float" => SampleType::F32,
        "double" => SampleType::F64,
        "block" => return Err("type 'block' is not supported".into()),
        _ => return Err(format!("type {} is not a NRRD type", quote(&t))),
    })
}

/// `(1,0,0) (0,0.5,0) none`: one vector or `none` per axis.
fn parse_directions(s: &str) -> Result<Vec<Option<Vec<f64>>>, String> {
    let mut out = Vec::new();
    let mut rest = s.trim_start();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r;
        } else if let Some(r) = rest.strip_prefix('(') {
            let close = r
                .find(')')
                .ok_or("'space directions' has a '(' without ')'")?;
            let v = r[..close]
                .split(',')
                .map(|c| parse_float(c.trim(), "space directions"))
                .collect::<Result<Vec<_>, _>>()?;
            out.push(Some(v));
            rest = &r[close + 1..];
        } else {
            return Err(format!(
                "'space directions' entry {} is neither a vector nor none",
                quote(rest)
            ));
        }
        rest = rest.trim_start();
    }
    Ok(out)
}

fn parse_int(s: &str, field: &str) -> Result<i64, String> {
    s.parse()
        .map_err(|_| format!("'{field}' value {} is not an integer", quote(s)))
}

/// Rust's float parser reads `nan`, `inf` and `-inf` case-insensitively, which NRRD allows.
fn parse_float(s: &str, field: &str) -> Result<f64, String> {
    s.parse()
        .map_err(|_| format!("'{field}' value {} is not a number", quote(s)))
}

/// Header lines without their `\n` or `\r\n`.
struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Iterator for Lines<'a> {
    type Item = &'a [u8];
    fn next(&mut self) -> Option<&'a [u8]> {
        let rest = self.bytes.get(self.pos..).filter(|r| !r.is_empty())?;
        let (line, used) = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => (&rest[..i], i + 1),
            None => (rest, rest.len()),
        };
        self.pos += used;
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn skip_lines(data: &[u8], n: usize) -> Result<&[u8], String> {
    let mut rest = data;
    for i in 0..n {
        let nl = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| format!("'line skip: {n}' but the data file has only {i} lines"))?;
        rest = &rest[nl + 1..];
    }
    Ok(rest)
}

fn after(data: &[u8], skip: usize) -> Result<&[u8], String> {
    data.get(skip..).ok_or_else(|| {
        format!(
            "'byte skip: {skip}' but the data has only {} bytes",
            data.len()
        )
    })
}

/// Two hex digits per byte, whitespace anywhere between them.
fn unhex(text: &[u8], nbytes: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(nbytes.min(text.len() / 2));
    let mut digits = text.iter().filter(|c| !c.is_ascii_whitespace());
    while out.len() < nbytes {
        let mut byte = 0u8;
        for _ in 0..2 {
            let Some(&c) = digits.next() else {
                return Err(format!(
                    "hex data ends after {} of {nbytes} bytes",
                    out.len()
                ));
            };
            let v = (c as char)
                .to_digit(16)
                .ok_or_else(|| format!("hex data has a non-hex character {:?}", c as char))?;
            byte = byte << 4 | v as u8;
        }
        out.push(byte);
    }
    Ok(out)
}

/// Whitespace- (or comma-) separated numbers, one per sample.
fn parse_ascii(text: &[u8], layout: &Layout) -> Result<Vec<f32>, String> {
    let n = layout.nbytes / layout.ty.size();
    let mut out = Vec::with_capacity(n.min(text.len() / 2 + 1));
    let words = text
        .split(|c| c.is_ascii_whitespace() || *c == b',')
        .filter(|w| !w.is_empty());
    for w in words.take(n) {
        let s = std::str::from_utf8(w).map_err(|_| "ascii data is not text".to_string())?;
        out.push(parse_float(s, "ascii data")? as f32);
    }
    if out.len() < n {
        return Err(format!(
            "header says {} but the ascii data has {} values",
            layout.describe(),
            out.len()
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{gz, scratch};
    use super::super::{load, load_bytes};
    use super::*;

    fn load_mem(b: &[u8]) -> Result<Volume, String> {
        load_bytes(b, Format::Nrrd, &LoadOptions::default()).map_err(|e| e.to_string())
    }

    fn with_data(header: &str, data: &[u8]) -> Vec<u8> {
        let mut v = header.as_bytes().to_vec();
        v.extend(data);
        v
    }

    fn i16s_be(n: i16) -> Vec<u8> {
        (0..n).flat_map(|i| (i * 3 - 7).to_be_bytes()).collect()
    }

    #[test]
    fn attached_raw_gzip_ascii_hex() {
        let be = i16s_be(24);
        let want: Vec<f32> = (0..24).map(|i| (i * 3 - 7) as f32).collect();
        let head = |enc: &str| {
            format!(
                "NRRD0005\r\n# comment é\r\nTYPE: signed short int\r\ndimension: 3\r\n\
                 sizes: 4 3 2\r\nendian: big\r\nencoding: {enc}\r\n\
                 space directions: (0.5,0,0) (0, -2, 0) ( 0 , 0 , 3 )\r\n\
                 DWMRI_b-value:=1000\r\nkinds: domain domain domain\r\n\r\n"
            )
        };
        let hex: String = be.iter().map(|b| format!("{b:02x} ")).collect();
        let ascii: String = want.iter().map(|v| format!("{v}\n")).collect();
        for (enc, data) in [
            ("raw", be.clone()),
            ("gzip", gz(&be)),
            ("hex", hex.into_bytes()),
            ("text", ascii.into_bytes()),
        ] {
            let v = load_mem(&with_data(&head(enc), &data)).unwrap();
            assert_eq!(v.dims, [4, 3, 2], "{enc}");
            assert_eq!(v.spacing, [0.5, 2.0, 3.0], "{enc}");
            assert_eq!(v.data, want, "{enc}");
            assert_eq!((v.format, v.dtype), (Format::Nrrd, "int16"));
        }
    }

    #[test]
    fn every_type_spelling() {
        let cases: [(&str, SampleType); 11] = [
            ("signed char", SampleType::I8),
            ("uchar", SampleType::U8),
            ("Unsigned Char", SampleType::U8),
            ("short int", SampleType::I16),
            ("unsigned short int", SampleType::U16),
            ("signed int", SampleType::I32),
            ("uint32_t", SampleType::U32),
            ("signed long long int", SampleType::I64),
            ("ulonglong", SampleType::U64),
            ("float", SampleType::F32),
            ("double", SampleType::F64),
        ];
        for (name, ty) in cases {
            assert_eq!(parse_type(name), Ok(ty), "{name}");
            let h = format!(
                "NRRD0004\ntype: {name}\ndimension: 1\nsizes: 2\nendian: little\n\
                 encoding: raw\n\n"
            );
            let v = load_mem(&with_data(&h, &vec![1u8; 2 * ty.size()])).unwrap();
            assert_eq!((v.dims, v.dtype), ([2, 1, 1], ty.name()));
        }
        assert!(parse_type("char").is_err());
        assert!(parse_type("block").is_err());
    }

    #[test]
    fn skips_and_four_dimensions() {
        // byte skip after the blank line, spacings, dimension 4 with a leading size-1 axis.
        let h = "NRRD0004\ntype: float\ndimension: 4\nsizes: 1 2 1 2\nspacings: nan 0.5 2 3\n\
                 endian: little\nencoding: raw\nbyte skip: 3\n\n";
        let d: Vec<u8> = [1f32, 2., 3., 4.]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let v = load_mem(&with_data(h, &[[9u8; 3].as_slice(), &d].concat())).unwrap();
        assert_eq!((v.dims, v.spacing), ([2, 1, 2], [0.5, 2.0, 3.0]));
        assert_eq!(v.data, vec![1.0, 2.0, 3.0, 4.0]);
        // byte skip -1: the data is the file's tail.
        let h = "NRRD0004\ntype: uint8\ndimension: 2\nsizes: 2 2\nencoding: raw\nbyte skip: -1\n\n";
        let v = load_mem(&with_data(h, &[7, 7, 7, 1, 2, 3, 4])).unwrap();
        assert_eq!((v.dims, v.data), ([2, 2, 1], vec![1.0, 2.0, 3.0, 4.0]));
        // byte skip applies to the inflated data.
        let h = "NRRD0004\ntype: uint8\ndimension: 1\nsizes: 2\nencoding: gzip\nbyte skip: 2\n\n";
        let v = load_mem(&with_data(h, &gz(&[0, 0, 5, 6]))).unwrap();
        assert_eq!(v.data, vec![5.0, 6.0]);
        let h = "NRRD0004\ntype: float\ndimension: 4\nsizes: 3 2 2 2\nendian: little\n\
                 encoding: raw\n\n";
        assert!(load_mem(&with_data(h, &[0; 96]))
            .unwrap_err()
            .contains("not a scalar volume"));
    }

    #[test]
    fn detached_header_with_line_skip() {
        let dir = scratch("nhdr");
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let data = [b"P5\n2 2\n255\n".as_slice(), &[10, 20, 30, 40]].concat();
        std::fs::write(dir.join("sub/img.pgm"), &data).unwrap();
        let h = "NRRD0001\ntype: unsigned char\ndimension: 2\nsizes: 2 2\nencoding: raw\n\
                 data file: ./sub/img.pgm\nline skip: 3\n";
        std::fs::write(dir.join("img.nhdr"), h).unwrap();
        let v = load(&dir.join("img.nhdr"), &LoadOptions::default()).unwrap();
        assert_eq!(v.data, vec![10.0, 20.0, 30.0, 40.0]);
        // From memory there is no folder to find the data in.
        let e = load_mem(h.as_bytes()).unwrap_err();
        assert!(e.contains("separate file"), "{e}");
        let missing = h.replace("img.pgm", "nope.raw");
        std::fs::write(dir.join("bad.nhdr"), missing).unwrap();
        let e = load(&dir.join("bad.nhdr"), &LoadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("nope.raw: cannot read"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn hostile_headers_are_errors() {
        let ok =
            "NRRD0004\ntype: short\ndimension: 3\nsizes: 2 2 2\nendian: little\nencoding: raw\n\n";
        assert!(load_mem(&with_data(ok, &[0; 16])).is_ok());
        let sub = |a: &str, b: &str| ok.replace(a, b);
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"NRRD0009\n".to_vec(), "version"),
            (b"P5\n".to_vec(), "no NRRD000x magic"),
            (gz(ok.as_bytes()), "gzip-compressed as a whole"),
            (
                with_data(ok, &[0; 15]),
                "header says 2x2x2 int16 (16 bytes) but the data has 15 bytes",
            ),
            (with_data(&sub("raw", "bzip2"), &[]), "encoding \"bzip2\""),
            (with_data(&sub("short", "complex"), &[]), "not a NRRD type"),
            (
                with_data(&sub("2 2 2", "2 -2 2"), &[]),
                "size -2 is not positive",
            ),
            (
                with_data(&sub("2 2 2", "2 0 2"), &[]),
                "size 0 is not positive",
            ),
            (
                with_data(&sub("2 2 2", "2 2"), &[]),
                "'sizes' has 2 entries",
            ),
            (
                with_data(&sub("2 2 2", "99999999999 99999999999 99999999999"), &[]),
                "too large",
            ),
            (
                with_data(&sub("2 2 2", "4000 4000 4000"), &[]),
                "over the limit",
            ),
            (with_data(&sub("endian: little\n", ""), &[]), "no 'endian'"),
            (
                with_data(&sub("dimension: 3", "dimension: 99"), &[]),
                "dimension 99",
            ),
            (with_data(&sub("type: short\n", ""), &[]), "no 'type'"),
            (
                with_data(&sub("type: short\n", "type: short\ntype: short\n"), &[]),
                "twice",
            ),
            (
                with_data(&sub("type: short", "type: \u{ff}"), &[]),
                "not a NRRD type",
            ),
            (with_data(&sub("raw", "gzip"), &[0; 16]), "gzip magic"),
            (
                with_data(&sub("raw", "gzip"), &gz(&[0; 17])),
                "more than 16 bytes",
            ),
            (
                with_data(&sub("raw", "gzip"), &gz(&[0; 15])),
                "but the data has 15 bytes",
            ),
            (
                with_data(&sub("raw", "gzip\nbyte skip: -1"), &gz(&[0; 16])),
                "only allowed",
            ),
            (
                with_data(&sub("raw", "raw\nbyte skip: 100"), &[0; 16]),
                "byte skip: 100",
            ),
            (
                with_data(&sub("raw", "raw\nline skip: 3"), b"a\nb\n"),
                "only 2 lines",
            ),
            (with_data(&sub("raw", "hex"), b"00 0g"), "non-hex"),
            (with_data(&sub("raw", "ascii"), b"1 2 3"), "has 3 values"),
            (
                with_data(&sub("raw", "ascii"), b"1 2 3 x 5 6 7 8"),
                "not a number",
            ),
            (
                with_data(&sub("raw", "ascii"), b"1 2 3 nan 5 6 7 8"),
                "NaN or infinite",
            ),
            (
                with_data(&sub("raw", "raw\ndata file: LIST"), &[]),
                "several files",
            ),
            (
                with_data(&sub("raw", "raw\nspace directions: (1,0,0) (0,1,0"), &[]),
                "without ')'",
            ),
            (
                with_data(&sub("raw", "raw\nspace directions: (1,0,0) [0,1,0]"), &[]),
                "neither",
            ),
            (
                with_data(&sub("raw", "raw\nspacings: 1 1"), &[]),
                "'spacings' has 2",
            ),
            (
                with_data(&sub("raw", "raw\ngarbage"), &[]),
                "neither 'field: value'",
            ),
            (ok.trim_end().as_bytes().to_vec(), "no blank line"),
            (
                [b"NRRD0004\n".as_slice(), &[b'#'; MAX_HEADER_LEN + 10]].concat(),
                "no blank line",
            ),
            (
                // Non-UTF-8 text in a field that is not interpreted is tolerated.
                [b"NRRD0004\n".as_slice(), &[b'x'; 30], b": \xff\n\n"].concat(),
                "no 'dimension'",
            ),
            (
                [b"NRRD0004\ntype: short\n\xff\xfe: x\n\n".as_slice()].concat(),
                "not UTF-8",
            ),
        ];
        for (b, want) in cases {
            let e = load_mem(&b).unwrap_err();
            assert!(
                e.starts_with("NRRD data: ") && e.contains(want),
                "{want}: {e}"
            );
        }
    }
}
