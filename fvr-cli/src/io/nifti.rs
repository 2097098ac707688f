//! NIfTI-1 single-file images (`.nii`, and `.nii.gz` inflated on the fly).
//!
//! Follows `nifti1.h`: the 348-byte header, byte order detected by which reading of
//! `sizeof_hdr` gives 348, magic `n+1\0`, `dim[1..3]` as `[nx, ny, nz]` (x fastest, as NIfTI
//! stores it), `pixdim[1..3]` as spacing (in the file's `xyzt_units`, usually mm), data at
//! `vox_offset`, and `scl_slope`/`scl_inter` applied when the slope is finite and non-zero.
//!
//! In: uint8, int8, int16, uint16, int32, uint32, int64, uint64, float32, float64. Out: a
//! [`Volume`] whose `dtype` is the stored type (even when scaling made the values fractional).
//! Refused with a message: NIfTI-2, `.hdr`/`.img` pairs, 4-D and higher images with more than
//! one volume, complex and RGB types. The qform/sform orientation is not applied: axes stay in
//! storage order, which is what the project's convention asks for.

use super::input::{is_gzip, Input};
use super::sample::{widen, Endian, Fields, SampleType};
use super::{quote_bytes, Format, Layout, LoadOptions, Volume};

const HEADER_LEN: usize = 348;
/// Where data starts when a single-file header says 0 (a writer bug nibabel also repairs).
const DEFAULT_VOX_OFFSET: usize = 352;

pub(super) fn read(bytes: &[u8], opts: &LoadOptions) -> Result<Volume, String> {
    let mut input = Input::new(bytes, is_gzip(bytes));
    let h = &input.prefix(HEADER_LEN)?.to_vec();
    if h.len() < HEADER_LEN {
        return Err(format!(
            "truncated: a NIfTI-1 header is 348 bytes but the file has {}",
            h.len()
        ));
    }
    let endian = [Endian::Little, Endian::Big]
        .into_iter()
        .find(|&endian| Fields { bytes: h, endian }.i32(0) == HEADER_LEN as i32);
    let Some(endian) = endian else {
        let n = Fields {
            bytes: h,
            endian: Endian::Little,
        }
        .i32(0);
        return Err(if n == 540 || n.swap_bytes() == 540 {
            "NIfTI-2 files are not supported (only NIfTI-1)".to_string()
        } else {
            format!("not a NIfTI-1 file (sizeof_hdr is {n}, not 348)")
        });
    };
    let f = Fields { bytes: h, endian };
    match &h[344..348] {
        b"n+1\0" => {}
        b"ni1\0" => {
            return Err(
                "the header says its data is in a separate .img file (magic \"ni1\"); \
                        only single-file .nii is supported"
                    .into(),
            )
        }
        m => {
            return Err(format!(
                "bad magic {} (want \"n+1\"); Analyze 7.5 files are not supported",
                quote_bytes(m)
            ))
        }
    }

    let ndim = f.i16(40);
    if !(1..=7).contains(&ndim) {
        return Err(format!("dim[0] is {ndim}; it must be 1 to 7"));
    }
    let ndim = ndim as usize;
    let mut dims = [1usize; 3];
    for i in 1..=ndim {
        let d = f.i16(40 + 2 * i);
        if d <= 0 {
            return Err(format!("dim[{i}] is {d}; sizes must be positive"));
        }
        if i <= 3 {
            dims[i - 1] = d as usize;
        } else if d > 1 {
            return Err(format!(
                "a {ndim}-D image (dim[{i}] = {d}) is not a single volume; only 3-D is supported"
            ));
        }
    }

    let code = f.i16(70);
    let ty = match code {
        2 => SampleType::U8,
        4 => SampleType::I16,
        8 => SampleType::I32,
        16 => SampleType::F32,
        64 => SampleType::F64,
        256 => SampleType::I8,
        512 => SampleType::U16,
        768 => SampleType::U32,
        1024 => SampleType::I64,
        1280 => SampleType::U64,
        _ => {
            let name = match code {
                1 => "binary",
                32 => "complex64",
                128 => "RGB24",
                1536 => "float128",
                1792 => "complex128",
                2048 => "complex256",
                2304 => "RGBA32",
                _ => "unknown",
            };
            return Err(format!("datatype {code} ({name}) is not supported"));
        }
    };

    let spacing = [1, 2, 3].map(|i| {
        let p = widen(f.f32(76 + 4 * i).abs());
        if p.is_finite() && p > 0.0 {
            p
        } else {
            1.0
        }
    });

    let vox = f.f32(108);
    let vox_offset = match vox {
        0.0 => DEFAULT_VOX_OFFSET,
        v if v >= HEADER_LEN as f32 && v.fract() == 0.0 && v < 1e15 => v as usize,
        v => {
            return Err(format!(
                "vox_offset {v} is not a whole number of bytes >= 348"
            ))
        }
    };

    let layout = Layout::new(dims, ty, opts.max_bytes)?;
    let end = layout.end(vox_offset)?;
    let all = input.upto(end, "what the header declares")?;
    let mut data = layout.decode(all.get(vox_offset..).unwrap_or(&[]), endian)?;

    let (slope, inter) = (f.f32(112), f.f32(116));
    if slope.is_finite() && slope != 0.0 {
        // A NaN intercept with a usable slope is read as "no offset", as nibabel does.
        let inter = if inter.is_finite() { inter } else { 0.0 };
        for v in &mut data {
            *v = *v * slope + inter;
        }
    }

    Ok(Volume {
        dims,
        spacing,
        data,
        format: Format::Nifti,
        dtype: ty.name(),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::load_bytes;
    use super::super::test_util::gz;
    use super::*;

    /// A minimal single-file NIfTI-1 image; fields are written in `endian`.
    pub fn nii(
        dim: &[i16],
        datatype: i16,
        pixdim: [f32; 3],
        slope_inter: (f32, f32),
        data: &[u8],
        endian: Endian,
    ) -> Vec<u8> {
        let mut h = vec![0u8; 352];
        let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| {
            let mut b = b.to_vec();
            if endian == Endian::Big {
                b.reverse();
            }
            h[at..at + b.len()].copy_from_slice(&b);
        };
        put(&mut h, 0, &348i32.to_le_bytes());
        put(&mut h, 40, &(dim.len() as i16).to_le_bytes());
        for (i, d) in dim.iter().enumerate() {
            put(&mut h, 42 + 2 * i, &d.to_le_bytes());
        }
        put(&mut h, 70, &datatype.to_le_bytes());
        for (i, p) in pixdim.iter().enumerate() {
            put(&mut h, 80 + 4 * i, &p.to_le_bytes());
        }
        put(&mut h, 108, &352f32.to_le_bytes());
        put(&mut h, 112, &slope_inter.0.to_le_bytes());
        put(&mut h, 116, &slope_inter.1.to_le_bytes());
        h[344..348].copy_from_slice(b"n+1\0");
        h.extend(data);
        h
    }

    fn load(b: &[u8]) -> Result<Volume, String> {
        load_bytes(b, Format::Nifti, &LoadOptions::default()).map_err(|e| e.to_string())
    }

    #[test]
    fn both_byte_orders_scaling_and_gzip() {
        let le: Vec<u8> = (0..24).flat_map(|i: i16| (i - 3).to_le_bytes()).collect();
        let be: Vec<u8> = (0..24).flat_map(|i: i16| (i - 3).to_be_bytes()).collect();
        for (endian, data) in [(Endian::Little, &le), (Endian::Big, &be)] {
            let b = nii(&[4, 3, 2], 4, [0.5, -0.7, 2.0], (2.0, 10.0), data, endian);
            for bytes in [b.clone(), gz(&b)] {
                let v = load(&bytes).unwrap();
                assert_eq!(v.dims, [4, 3, 2]);
                assert_eq!(v.spacing, [0.5, 0.7, 2.0]);
                assert_eq!((v.data[0], v.data[23]), (4.0, 50.0));
                assert_eq!((v.format, v.dtype), (Format::Nifti, "int16"));
            }
        }
        // slope 0 means unscaled; a 4-D image with one volume is a volume.
        let f: Vec<u8> = [1.5f32, 2.5].iter().flat_map(|v| v.to_le_bytes()).collect();
        let v = load(&nii(
            &[2, 1, 1, 1],
            16,
            [1.0; 3],
            (0.0, 5.0),
            &f,
            Endian::Little,
        ))
        .unwrap();
        assert_eq!((v.dims, v.data), ([2, 1, 1], vec![1.5, 2.5]));
    }

    #[test]
    fn every_listed_datatype_decodes() {
        let cases: [(i16, &[u8], f32); 8] = [
            (2, &[200], 200.0),
            (256, &[0xff], -1.0),
            (4, &(-300i16).to_le_bytes(), -300.0),
            (512, &60000u16.to_le_bytes(), 60000.0),
            (8, &(-70000i32).to_le_bytes(), -70000.0),
            (768, &3_000_000_000u32.to_le_bytes(), 3.0e9),
            (16, &1.25f32.to_le_bytes(), 1.25),
            (64, &(-2.5f64).to_le_bytes(), -2.5),
        ];
        for (code, bytes, want) in cases {
            let v = load(&nii(
                &[1, 1, 1],
                code,
                [1.0; 3],
                (0.0, 0.0),
                bytes,
                Endian::Little,
            ));
            assert_eq!(v.unwrap().data, vec![want], "datatype {code}");
        }
    }

    #[test]
    fn hostile_headers_are_errors() {
        let d = [0u8; 8];
        let ok = nii(&[2, 2, 1], 4, [1.0; 3], (0.0, 0.0), &d, Endian::Little);
        assert!(load(&ok).is_ok());
        let mut cases: Vec<(Vec<u8>, &str)> = vec![
            (ok[..300].to_vec(), "truncated"),
            (ok[..354].to_vec(), "but the data has 2 bytes"),
            (
                nii(&[2, 2, 1], 32, [1.0; 3], (0.0, 0.0), &d, Endian::Little),
                "complex64",
            ),
            (
                nii(&[2, -2, 1], 4, [1.0; 3], (0.0, 0.0), &d, Endian::Little),
                "dim[2] is -2",
            ),
            (
                nii(&[2, 0, 1], 4, [1.0; 3], (0.0, 0.0), &d, Endian::Little),
                "dim[2] is 0",
            ),
            (
                nii(&[1, 1, 1, 2], 4, [1.0; 3], (0.0, 0.0), &d, Endian::Little),
                "4-D",
            ),
            (
                nii(
                    &[32767, 32767, 32767],
                    64,
                    [1.0; 3],
                    (0.0, 0.0),
                    &d,
                    Endian::Big,
                ),
                "limit",
            ),
            (
                nii(
                    &[2, 2, 1],
                    16,
                    [1.0; 3],
                    (0.0, 0.0),
                    &[0; 16],
                    Endian::Little,
                ),
                "",
            ),
        ];
        cases.last_mut().unwrap().0[352..356].copy_from_slice(&f32::INFINITY.to_le_bytes());
        cases.last_mut().unwrap().1 = "NaN or infinite";
        let mut m = ok.clone();
        m[344..348].copy_from_slice(b"ni1\0");
        cases.push((m, "separate .img"));
        let mut m = ok.clone();
        m[0..4].copy_from_slice(&540i32.to_le_bytes());
        cases.push((m, "NIfTI-2"));
        let mut m = ok.clone();
        m[0..4].copy_from_slice(b"\x00\x00\x00\x00");
        cases.push((m, "not a NIfTI-1 file"));
        let mut m = ok.clone();
        m[40..42].copy_from_slice(&9i16.to_le_bytes());
        cases.push((m, "dim[0] is 9"));
        let mut m = ok.clone();
        m[108..112].copy_from_slice(&f32::NAN.to_le_bytes());
        cases.push((m, "vox_offset"));
        let mut m = ok.clone();
        m[108..112].copy_from_slice(&1e30f32.to_le_bytes());
        cases.push((m, "vox_offset"));
        // A gzip stream longer than the header declares: one extra byte.
        let mut long = ok.clone();
        long.push(0);
        cases.push((gz(&long), "more than 360 bytes"));
        cases.push((gz(&ok)[..40].to_vec(), "gzip"));
        for (b, want) in cases {
            let e = load(&b).unwrap_err();
            assert!(
                e.starts_with("NIfTI-1 data: ") && e.contains(want),
                "{want}: {e}"
            );
        }
    }
}
