//! Headerless ("raw") volumes.
//!
//! In: the file's bytes and a [`RawSpec`](super::RawSpec) (dims `[nx, ny, nz]` with x fastest,
//! sample type, byte order, header bytes to skip). Out: a [`Volume`] with unit spacing.
//!
//! A raw file has no magic to tell gzip from data, so only [`load`](super::load) of a name
//! ending in `.gz` inflates it (no further than the layout needs); [`load_bytes`](super::load_bytes)
//! never does.
//!
//! With no header to cross-check, the one safeguard against a mistyped layout is the file size,
//! so the bytes after the offset must match the layout exactly: a longer file is refused too.

use super::input::Input;
use super::{Format, Layout, LoadOptions, Volume};

pub(super) fn read(bytes: &[u8], opts: &LoadOptions, gzip: bool) -> Result<Volume, String> {
    let spec = opts.raw.ok_or(
        "a raw file needs its layout (LoadOptions::raw: dims, sample type, byte order, offset)",
    )?;
    let layout = Layout::new(spec.dims, spec.dtype, opts.max_bytes)?;
    let offset =
        usize::try_from(spec.offset).map_err(|_| format!("offset {} is too large", spec.offset))?;
    let mut input;
    let file = if gzip {
        input = Input::new(bytes, true);
        input.upto(layout.end(offset)?, "what the layout declares")?
    } else {
        bytes
    };
    let data = file.get(offset..).ok_or_else(|| {
        format!(
            "offset {offset} is past the end of the {}-byte file",
            file.len()
        )
    })?;
    if data.len() != layout.nbytes {
        return Err(format!(
            "the layout says {} but the file has {} bytes after offset {offset}",
            layout.describe(),
            data.len(),
        ));
    }
    Ok(Volume {
        dims: spec.dims,
        spacing: [1.0; 3],
        data: layout.decode(data, spec.endian)?,
        format: Format::Raw,
        dtype: spec.dtype.name(),
    })
}

#[cfg(test)]
mod tests {
    use super::super::{load_bytes, Endian, RawSpec, SampleType};
    use super::*;

    fn opts(dims: [usize; 3], dtype: SampleType, endian: Endian, offset: u64) -> LoadOptions {
        LoadOptions {
            raw: Some(RawSpec {
                dims,
                dtype,
                endian,
                offset,
            }),
            ..LoadOptions::default()
        }
    }

    #[test]
    fn raw_with_offset_and_big_endian() {
        let mut b = vec![9u8; 5];
        for i in 0..6u16 {
            b.extend((i * 1000).to_be_bytes());
        }
        let o = opts([3, 2, 1], SampleType::U16, Endian::Big, 5);
        let v = load_bytes(&b, Format::Raw, &o).unwrap();
        assert_eq!(v.dims, [3, 2, 1]);
        assert_eq!(v.data, vec![0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0]);
        assert_eq!((v.format, v.dtype), (Format::Raw, "uint16"));
    }

    #[test]
    fn raw_size_mismatch_and_missing_spec_are_errors() {
        let b = vec![0u8; 100];
        let o = |dims, off| opts(dims, SampleType::F32, Endian::Little, off);
        assert!(load_bytes(&b, Format::Raw, &o([5, 5, 1], 0)).is_ok());
        let e = load_bytes(&b, Format::Raw, &o([4, 5, 1], 0)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "raw data: the layout says 4x5x1 float32 (80 bytes) but the file has 100 bytes \
             after offset 0"
        );
        assert!(load_bytes(&b, Format::Raw, &o([5, 5, 2], 0)).is_err());
        assert!(load_bytes(&b, Format::Raw, &o([5, 5, 1], 101))
            .unwrap_err()
            .to_string()
            .contains("past the end"));
        assert!(load_bytes(&b, Format::Raw, &o([0, 5, 1], 0)).is_err());
        let e = load_bytes(&b, Format::Raw, &LoadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("needs its layout"));
    }
}
