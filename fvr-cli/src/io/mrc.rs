//! MRC / CCP4 density maps (`.mrc`, `.map`, `.ccp4`, `.mrcs`, `.rec`; `.gz` inflated on the fly).
//!
//! Follows MRC2014 (Cheng et al., J. Struct. Biol. 192, 2015): a 1024-byte header of 4-byte
//! words, `MAP ` at byte 208, the machine stamp at 212 for byte order, `nsymbt` bytes of
//! extended header skipped, then the samples with columns fastest.
//!
//! In: modes 0 (int8; unsigned when an IMOD header says bytes are unsigned), 1 (int16),
//! 2 (float32), 6 (uint16), 12 (float16). Out: a [`Volume`] permuted by `mapc/mapr/maps` so
//! that x (the map's X axis) is fastest, with spacing `cella / (mx, my, mz)` in Å per voxel
//! (1.0 where the header gives none). Complex modes 3 and 4 and packed 4-bit mode 101 are
//! refused with a message.

use super::input::{is_gzip, Input};
use super::sample::{widen, Endian, Fields, SampleType};
use super::{permuted, reorder, Format, Layout, LoadOptions, Volume};

const HEADER_LEN: usize = 1024;
/// IMOD marks headers that carry its flags word with this stamp at byte 152.
const IMOD_STAMP: i32 = 1_146_047_817;
/// IMOD flag bit: mode-0 bytes are signed. Without it an IMOD file's bytes are unsigned.
const IMOD_SIGNED_BYTES: i32 = 1;

pub(super) fn read(bytes: &[u8], opts: &LoadOptions) -> Result<Volume, String> {
    // A plain map has "MAP " at 208, which rules out reading its first bytes as gzip magic.
    let gzip = is_gzip(bytes) && bytes.get(208..212) != Some(b"MAP ");
    let mut input = Input::new(bytes, gzip);
    let h = &input.prefix(HEADER_LEN)?.to_vec();
    if h.len() < HEADER_LEN {
        return Err(format!(
            "truncated: an MRC header is 1024 bytes but the file has {}",
            h.len()
        ));
    }
    if &h[208..212] != b"MAP " {
        return Err("not an MRC2000/2014 file (no \"MAP \" at byte 208)".into());
    }
    let endian = match h[212..214] {
        [0x44, 0x44 | 0x41] => Endian::Little,
        [0x11, 0x11] => Endian::Big,
        // Some writers leave the stamp zero; then the byte order that gives a sane header wins.
        _ => [Endian::Little, Endian::Big]
            .into_iter()
            .find(|&endian| plausible(&Fields { bytes: h, endian }))
            .ok_or("the machine stamp is unknown and neither byte order gives a sane header")?,
    };
    let f = Fields { bytes: h, endian };

    let n = [0, 4, 8].map(|at| f.i32(at));
    for (i, &v) in n.iter().enumerate() {
        if v <= 0 {
            let name = ["nx", "ny", "nz"][i];
            return Err(format!("{name} is {v}; sizes must be positive"));
        }
    }
    let stored = n.map(|v| v as usize);

    let mode = f.i32(12);
    let ty = match mode {
        0 => {
            let imod = f.i32(152) == IMOD_STAMP;
            if imod && f.i32(156) & IMOD_SIGNED_BYTES == 0 {
                SampleType::U8
            } else {
                SampleType::I8
            }
        }
        1 => SampleType::I16,
        2 => SampleType::F32,
        6 => SampleType::U16,
        12 => SampleType::F16,
        3 | 4 => return Err(format!("mode {mode} (complex) is not supported")),
        101 => return Err("mode 101 (packed 4-bit) is not supported".into()),
        m => return Err(format!("mode {m} is not an MRC2014 mode")),
    };

    let map = [64, 68, 72].map(|at| f.i32(at));
    let axis_of = match map {
        // Some old writers leave the axis words zero; they mean the standard order.
        [0, 0, 0] => [0, 1, 2],
        m if is_permutation(m) => m.map(|a| (a - 1) as usize),
        m => {
            return Err(format!(
                "mapc/mapr/maps are {}/{}/{}; they must be a permutation of 1, 2, 3",
                m[0], m[1], m[2]
            ))
        }
    };

    let nsymbt = f.i32(92);
    let ext = usize::try_from(nsymbt)
        .map_err(|_| format!("nsymbt (extended header length) is {nsymbt}"))?;
    let offset = HEADER_LEN + ext;

    let dims = permuted(stored, axis_of);
    let layout = Layout::new(dims, ty, opts.max_bytes)?;
    let end = layout.end(offset)?;
    let all = input.upto(end, "what the header declares")?;
    let data = layout.decode(all.get(offset..).unwrap_or(&[]), endian)?;
    let data = reorder(data, stored, axis_of);

    // Voxel size along the map's X, Y, Z: cell length over the number of intervals along it.
    let spacing = [0, 1, 2].map(|i| {
        let cell = widen(f.f32(40 + 4 * i));
        let m = f.i32(28 + 4 * i);
        let s = cell / m as f64;
        if m > 0 && s.is_finite() && s > 0.0 {
            s
        } else {
            1.0
        }
    });

    Ok(Volume {
        dims,
        spacing,
        data,
        format: Format::Mrc,
        dtype: ty.name(),
    })
}

fn is_permutation(m: [i32; 3]) -> bool {
    let mut seen = [false; 3];
    for a in m {
        match usize::try_from(a - 1).ok().and_then(|i| seen.get_mut(i)) {
            Some(s) if !*s => *s = true,
            _ => return false,
        }
    }
    true
}

fn plausible(f: &Fields) -> bool {
    let dims_ok = [0, 4, 8]
        .iter()
        .all(|&at| (1..=1 << 20).contains(&f.i32(at)));
    let mode_ok = matches!(f.i32(12), 0..=4 | 6 | 12 | 101);
    let map = [64, 68, 72].map(|at| f.i32(at));
    dims_ok && mode_ok && (map == [0, 0, 0] || is_permutation(map))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::load_bytes;
    use super::*;

    pub struct Mrc {
        pub n: [i32; 3],
        pub mode: i32,
        pub map: [i32; 3],
        pub cell: [f32; 3],
        pub m: [i32; 3],
        pub ext: Vec<u8>,
        pub stamp: [u8; 2],
        pub endian: Endian,
    }

    impl Mrc {
        pub fn new(n: [i32; 3], mode: i32) -> Self {
            Mrc {
                n,
                mode,
                map: [1, 2, 3],
                cell: [n[0] as f32, n[1] as f32, n[2] as f32],
                m: n,
                ext: Vec::new(),
                stamp: [0x44, 0x44],
                endian: Endian::Little,
            }
        }

        pub fn bytes(&self, data: &[u8]) -> Vec<u8> {
            let mut h = vec![0u8; HEADER_LEN];
            let mut put = |at: usize, v: [u8; 4]| {
                let mut v = v;
                if self.endian == Endian::Big {
                    v.reverse();
                }
                h[at..at + 4].copy_from_slice(&v);
            };
            for i in 0..3 {
                put(4 * i, self.n[i].to_le_bytes());
                put(28 + 4 * i, self.m[i].to_le_bytes());
                put(40 + 4 * i, self.cell[i].to_le_bytes());
                put(64 + 4 * i, self.map[i].to_le_bytes());
            }
            put(12, self.mode.to_le_bytes());
            put(92, (self.ext.len() as i32).to_le_bytes());
            h[208..212].copy_from_slice(b"MAP ");
            h[212..214].copy_from_slice(&self.stamp);
            h.extend(&self.ext);
            h.extend(data);
            h
        }
    }

    fn load(b: &[u8]) -> Result<Volume, String> {
        load_bytes(b, Format::Mrc, &LoadOptions::default()).map_err(|e| e.to_string())
    }

    #[test]
    fn axis_order_is_permuted_to_x_fastest() {
        // Columns along Z, rows along X, sections along Y (mapc=3, mapr=1, maps=2).
        // Stored (c, r, s) = (z, x, y); value = 100x + 10y + z.
        let (nx, ny, nz) = (4usize, 3usize, 2usize);
        let mut data = Vec::new();
        for y in 0..ny {
            for x in 0..nx {
                for z in 0..nz {
                    data.extend(((100 * x + 10 * y + z) as i16).to_le_bytes());
                }
            }
        }
        let mut m = Mrc::new([nz as i32, nx as i32, ny as i32], 1);
        m.map = [3, 1, 2];
        m.cell = [8.0, 3.0, 3.0]; // along X, Y, Z
        m.m = [4, 3, 2];
        m.ext = vec![0xaa; 80];
        let v = load(&m.bytes(&data)).unwrap();
        assert_eq!(v.dims, [nx, ny, nz]);
        assert_eq!(v.spacing, [2.0, 1.0, 1.5]);
        for (i, &val) in v.data.iter().enumerate() {
            let (x, y, z) = (i % nx, i / nx % ny, i / (nx * ny));
            assert_eq!(val, (100 * x + 10 * y + z) as f32);
        }
    }

    #[test]
    fn modes_and_byte_orders() {
        let mut m = Mrc::new([2, 1, 1], 2);
        m.endian = Endian::Big;
        m.stamp = [0x11, 0x11];
        let d: Vec<u8> = [1.5f32, -2.0]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        assert_eq!(load(&m.bytes(&d)).unwrap().data, vec![1.5, -2.0]);
        // Unknown stamp: the byte order is inferred from the header.
        m.stamp = [0, 0];
        assert_eq!(load(&m.bytes(&d)).unwrap().data, vec![1.5, -2.0]);
        let m = Mrc::new([2, 1, 1], 0);
        let v = load(&m.bytes(&[0xff, 0x7f])).unwrap();
        assert_eq!((v.data, v.dtype), (vec![-1.0, 127.0], "int8"));
        let m = Mrc::new([1, 1, 1], 6);
        assert_eq!(
            load(&m.bytes(&65535u16.to_le_bytes())).unwrap().data,
            vec![65535.0]
        );
        let m = Mrc::new([1, 1, 1], 12);
        assert_eq!(load(&m.bytes(&[0x00, 0x3c])).unwrap().data, vec![1.0]);
        // IMOD without the signed flag stores unsigned bytes.
        let mut b = Mrc::new([1, 1, 1], 0).bytes(&[200]);
        b[152..156].copy_from_slice(&IMOD_STAMP.to_le_bytes());
        assert_eq!(load(&b).unwrap().data, vec![200.0]);
        b[156] = 1;
        assert_eq!(load(&b).unwrap().data, vec![-56.0]);
    }

    #[test]
    fn hostile_headers_are_errors() {
        let d = [0u8; 16];
        let ok = Mrc::new([2, 2, 1], 2).bytes(&d);
        assert!(load(&ok).is_ok());
        let mut cases: Vec<(Vec<u8>, &str)> = vec![
            (ok[..1000].to_vec(), "truncated"),
            (ok[..1030].to_vec(), "but the data has 6 bytes"),
            (Mrc::new([2, 2, 1], 4).bytes(&d), "complex"),
            (Mrc::new([2, 2, 1], 101).bytes(&d), "4-bit"),
            (Mrc::new([2, 2, 1], 7).bytes(&d), "mode 7"),
            (Mrc::new([2, -2, 1], 2).bytes(&d), "ny is -2"),
            (Mrc::new([0, 2, 1], 2).bytes(&d), "nx is 0"),
            (Mrc::new([i32::MAX; 3], 2).bytes(&d), "too large to address"),
            (Mrc::new([2000; 3], 2).bytes(&d), "over the limit"),
        ];
        let mut m = Mrc::new([2, 2, 1], 2);
        m.map = [1, 1, 3];
        cases.push((m.bytes(&d), "permutation"));
        let mut b = ok.clone();
        b[92..96].copy_from_slice(&(-5i32).to_le_bytes());
        cases.push((b, "nsymbt"));
        let mut b = ok.clone();
        b[92..96].copy_from_slice(&i32::MAX.to_le_bytes());
        cases.push((b, "but the data has 0 bytes"));
        let mut b = ok.clone();
        b[208..212].copy_from_slice(b"PAM ");
        cases.push((b, "MAP"));
        let mut b = ok.clone();
        b[212..214].copy_from_slice(&[0, 0]);
        b[12..16].copy_from_slice(&[9, 9, 9, 9]);
        cases.push((b, "machine stamp"));
        let mut b = ok.clone();
        b[1024..1028].copy_from_slice(&f32::NEG_INFINITY.to_le_bytes());
        cases.push((
            b,
            "1 samples are NaN or infinite; the first is -inf at index 0",
        ));
        for (b, want) in cases {
            let e = load(&b).unwrap_err();
            assert!(
                e.starts_with("MRC data: ") && e.contains(want),
                "{want}: {e}"
            );
        }
    }
}
