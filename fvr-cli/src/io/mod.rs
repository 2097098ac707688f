//! Volume readers and image writers.
//!
//! In: a path (or bytes and a [`Format`]) and [`LoadOptions`]. Out: a [`Volume`] of `f32`
//! samples in the project's convention (DESIGN.md §2): a NumPy-style array `a[z][y][x]` with x
//! fastest, `index = x + nx*(y + ny*z)`. Readers:
//!
//! | format | module | spec followed |
//! | --- | --- | --- |
//! | NPY 1.0/2.0/3.0 | [`npy`] | NumPy NEP 1 / `numpy.lib.format` |
//! | NRRD 1–5, `.nrrd` and `.nhdr` | [`nrrd`] | Teem "Definition of NRRD File Format" |
//! | NIfTI-1 `.nii`, `.nii.gz` | [`nifti`] | `nifti1.h` (NIfTI DFWG) |
//! | MRC2014 / CCP4 | [`mrc`] | MRC2014 (Cheng et al. 2015), with IMOD's signed-byte flag |
//! | raw | [`raw`] | caller's [`RawSpec`] |
//! | PDB ATOM/HETATM | [`pdb`] | wwPDB format v3.3, coordinate section |
//!
//! Writers ([`write_npy_f32`], [`write_png`]) go through one helper that writes a temporary
//! file beside the target and renames it into place, so a failure never leaves a partial file.
//!
//! Hostile input is answered with a one-line [`LoadError`], never a panic: every size is
//! computed with checked arithmetic, the decoded size is checked against
//! [`LoadOptions::max_bytes`] before anything that large is allocated, gzip streams are inflated
//! no further than the header declares, and NaN/Inf samples are refused in one place after
//! decoding (`check_finite`).

mod atomic;
mod input;
pub mod mrc;
pub mod nifti;
pub mod npy;
pub mod nrrd;
pub mod pdb;
mod png_out;
pub mod raw;
mod sample;

pub(crate) use atomic::write_atomic;
pub use npy::write_npy_f32;
pub use png_out::write_png;
pub use sample::{Endian, SampleType};

use std::fmt;
use std::path::{Path, PathBuf};

/// A scalar volume in the project's convention.
#[derive(Clone, PartialEq)]
pub struct Volume {
    /// `[nx, ny, nz]`; x varies fastest in `data`.
    pub dims: [usize; 3],
    /// Physical voxel size along x, y, z (1.0 when the file does not say).
    pub spacing: [f64; 3],
    /// `nx*ny*nz` samples, `index = x + nx*(y + ny*z)`.
    pub data: Vec<f32>,
    /// Which reader produced it.
    pub format: Format,
    /// The stored sample type as read, e.g. `"int16"`; `"float32"` for PDB densities.
    pub dtype: &'static str,
}

impl Volume {
    /// Smallest and largest sample (both finite: loading refuses NaN and Inf).
    pub fn range(&self) -> (f32, f32) {
        self.data
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }
}

impl fmt::Debug for Volume {
    // The samples are left out: a derived Debug would print millions of numbers.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Volume")
            .field("dims", &self.dims)
            .field("spacing", &self.spacing)
            .field("format", &self.format)
            .field("dtype", &self.dtype)
            .field("data.len()", &self.data.len())
            .finish()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    Npy,
    Nrrd,
    Nifti,
    Mrc,
    Raw,
    Pdb,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Npy => "NPY",
            Format::Nrrd => "NRRD",
            Format::Nifti => "NIfTI-1",
            Format::Mrc => "MRC",
            Format::Raw => "raw",
            Format::Pdb => "PDB",
        }
    }

    /// The format a file name's extension implies (case-insensitive; a trailing `.gz` is looked
    /// through, since all readers but NRRD accept whole-file gzip, and NRRD explains).
    pub fn from_path(path: &Path) -> Option<Format> {
        let name = path.file_name()?.to_str()?.to_ascii_lowercase();
        let name = name.strip_suffix(".gz").unwrap_or(&name);
        let ext = name.rsplit_once('.')?.1;
        Some(match ext {
            "npy" => Format::Npy,
            "nrrd" | "nhdr" => Format::Nrrd,
            "nii" => Format::Nifti,
            "mrc" | "map" | "ccp4" | "mrcs" | "rec" => Format::Mrc,
            "pdb" | "ent" => Format::Pdb,
            "raw" => Format::Raw,
            _ => return None,
        })
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How to read a headerless file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawSpec {
    /// `[nx, ny, nz]`, x fastest in the file.
    pub dims: [usize; 3],
    pub dtype: SampleType,
    pub endian: Endian,
    /// Bytes to skip before the first sample.
    pub offset: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Layout of a raw file. When set, [`load`] reads the file as raw whatever its extension.
    pub raw: Option<RawSpec>,
    /// Voxel size in Å of the density grid a PDB file is turned into.
    pub pdb_resolution: f64,
    /// Refuse volumes whose decoded size exceeds this many bytes: the larger of `f32` samples
    /// and stored samples (`nx*ny*nz*max(4, sample size)`). It also caps the size of any file
    /// [`load`] reads and of a gzip-compressed PDB file once inflated. For fuzzing, set it to a
    /// few MiB: PDB grids are sized by atom coordinates, not by input length.
    pub max_bytes: u64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            raw: None,
            pdb_resolution: 1.0,
            max_bytes: 8 << 30,
        }
    }
}

/// Why a volume could not be loaded. Its `Display` is one line: the file (when known) and the
/// problem, e.g. `ct.nrrd: header says 512x512x300 int16 (157286400 bytes) but the data has
/// 1000 bytes`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadError {
    path: Option<PathBuf>,
    format: Option<Format>,
    message: String,
}

impl LoadError {
    fn new(path: Option<&Path>, format: Option<Format>, message: String) -> Self {
        // One line whatever the message quoted (OS errors, header text).
        let message = message.replace(['\n', '\r'], " ");
        LoadError {
            path: path.map(Path::to_path_buf),
            format,
            message,
        }
    }

    /// The problem, without the file name.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The file, for errors from [`load`].
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.path, self.format) {
            (Some(p), _) => write!(f, "{}: {}", p.display(), self.message),
            (None, Some(fmt)) => write!(f, "{} data: {}", fmt.name(), self.message),
            (None, None) => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for LoadError {}

/// Loads a volume, choosing the reader by extension (see [`Format::from_path`]); with
/// `opts.raw` set the file is read as raw whatever its name. Each reader checks its format's
/// magic number where it has one. A detached NRRD header's data file is found relative to the
/// header's folder.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Volume, LoadError> {
    let format = match opts.raw {
        Some(_) => Format::Raw,
        None => Format::from_path(path).ok_or_else(|| {
            LoadError::new(
                Some(path),
                None,
                "unknown extension; expected .npy, .nrrd, .nhdr, .nii, .nii.gz, .mrc, .map, \
                 .ccp4, .mrcs, .rec, .pdb, .ent (optionally .gz), or a raw layout"
                    .into(),
            )
        })?,
    };
    let fail = |m: String| LoadError::new(Some(path), Some(format), m);
    let bytes = read_file(path, opts.max_bytes).map_err(fail)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let gz_name = path.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    decode(&bytes, format, opts, Some(dir), gz_name).map_err(fail)
}

/// Reads a PDB file (gzip too) as `K` density grids, atom `a` weighing `weight(a)[k]` in grid
/// k ([`pdb::read_weighted`]); `bytes`, when given, stand for the file's content.
pub fn load_pdb_weighted<const K: usize>(
    path: &Path,
    bytes: Option<&[u8]>,
    opts: &LoadOptions,
    weight: impl Fn(&pdb::Atom) -> [f64; K],
) -> Result<pdb::Densities<K>, LoadError> {
    let fail = |m: String| LoadError::new(Some(path), Some(Format::Pdb), m);
    let owned;
    let bytes = match bytes {
        Some(b) => b,
        None => {
            owned = read_file(path, opts.max_bytes).map_err(fail)?;
            &owned
        }
    };
    pdb::read_weighted(bytes, opts, weight).map_err(fail)
}

/// [`load`] from memory. A detached NRRD header is an error here, since its data is elsewhere,
/// and raw data is never taken for gzip (there is no name to say so); nothing touches the file
/// system, so this is the entry point for fuzzing.
pub fn load_bytes(bytes: &[u8], format: Format, opts: &LoadOptions) -> Result<Volume, LoadError> {
    decode(bytes, format, opts, None, false).map_err(|m| LoadError::new(None, Some(format), m))
}

fn decode(
    bytes: &[u8],
    format: Format,
    opts: &LoadOptions,
    dir: Option<&Path>,
    gz_name: bool,
) -> Result<Volume, String> {
    let vol = match format {
        Format::Npy => npy::read(bytes, opts)?,
        Format::Nrrd => nrrd::read(bytes, opts, dir)?,
        Format::Nifti => nifti::read(bytes, opts)?,
        Format::Mrc => mrc::read(bytes, opts)?,
        Format::Raw => raw::read(bytes, opts, gz_name)?,
        Format::Pdb => pdb::read(bytes, opts)?,
    };
    debug_assert_eq!(vol.data.len(), vol.dims.iter().product::<usize>());
    check_finite(&vol)?;
    Ok(vol)
}

/// The one finiteness check, after decoding and any scaling, for every format.
fn check_finite(vol: &Volume) -> Result<(), String> {
    let mut bad = vol.data.iter().enumerate().filter(|(_, v)| !v.is_finite());
    let Some((first, &value)) = bad.next() else {
        return Ok(());
    };
    let count = 1 + bad.count();
    let [nx, ny, _] = vol.dims;
    let (x, y, z) = (first % nx, first / nx % ny, first / (nx * ny));
    Err(format!(
        "{count} samples are NaN or infinite; the first is {value} at index {first} \
         (x={x}, y={y}, z={z})"
    ))
}

/// Reads a whole file, refusing one larger than `max_bytes` before reading it.
fn read_file(path: &Path, max_bytes: u64) -> Result<Vec<u8>, String> {
    let len = std::fs::metadata(path)
        .map_err(|e| format!("cannot read: {e}"))?
        .len();
    if len > max_bytes {
        return Err(format!(
            "the file has {len} bytes, over the limit of {max_bytes} (LoadOptions::max_bytes)"
        ));
    }
    std::fs::read(path).map_err(|e| format!("cannot read: {e}"))
}

/// A header's claim about its data: dimensions and sample type, checked once for overflow,
/// zero sizes and the byte budget, so no reader allocates on an unchecked size.
#[derive(Clone, Copy, Debug)]
struct Layout {
    dims: [usize; 3],
    ty: SampleType,
    /// Stored bytes of the samples.
    nbytes: usize,
}

impl Layout {
    fn new(dims: [usize; 3], ty: SampleType, max_bytes: u64) -> Result<Self, String> {
        let [nx, ny, nz] = dims;
        if dims.contains(&0) {
            return Err(format!("header says {nx}x{ny}x{nz}: a size is zero"));
        }
        let too_big = || format!("header says {nx}x{ny}x{nz} {ty}, too large to address");
        let nvox = nx
            .checked_mul(ny)
            .and_then(|n| n.checked_mul(nz))
            .ok_or_else(too_big)?;
        let nbytes = nvox.checked_mul(ty.size()).ok_or_else(too_big)?;
        let decoded = nvox.checked_mul(ty.size().max(4)).ok_or_else(too_big)?;
        if decoded as u64 > max_bytes {
            return Err(format!(
                "header says {nx}x{ny}x{nz} {ty}, {decoded} bytes decoded, over the limit of \
                 {max_bytes} (LoadOptions::max_bytes)"
            ));
        }
        Ok(Layout { dims, ty, nbytes })
    }

    /// E.g. `512x512x300 int16 (157286400 bytes)`.
    fn describe(&self) -> String {
        let [nx, ny, nz] = self.dims;
        format!("{nx}x{ny}x{nz} {} ({} bytes)", self.ty, self.nbytes)
    }

    /// The samples' bytes from the start of `data` (trailing bytes are ignored).
    fn slice<'a>(&self, data: &'a [u8]) -> Result<&'a [u8], String> {
        data.get(..self.nbytes).ok_or_else(|| {
            format!(
                "header says {} but the data has {} bytes",
                self.describe(),
                data.len()
            )
        })
    }

    /// Checks that `data` holds the samples, then decodes them.
    fn decode(&self, data: &[u8], endian: Endian) -> Result<Vec<f32>, String> {
        Ok(sample::decode(self.slice(data)?, self.ty, endian))
    }

    /// The end offset of the samples in a file whose data starts at `offset`.
    fn end(&self, offset: usize) -> Result<usize, String> {
        offset
            .checked_add(self.nbytes)
            .ok_or_else(|| format!("data offset {offset} is too large"))
    }
}

/// The output dims when stored axis `k` (0 = fastest) becomes output axis `axis_of[k]` (0 = x).
fn permuted(stored: [usize; 3], axis_of: [usize; 3]) -> [usize; 3] {
    let mut dims = [0; 3];
    for k in 0..3 {
        dims[axis_of[k]] = stored[k];
    }
    dims
}

/// Reorders samples stored with axis `k` of length `stored[k]` so that it becomes output axis
/// `axis_of[k]` (a permutation of 0..3), giving x-fastest data of dims
/// [`permuted`]`(stored, axis_of)`. Used for MRC's mapc/mapr/maps and Fortran-ordered NPY.
fn reorder(data: Vec<f32>, stored: [usize; 3], axis_of: [usize; 3]) -> Vec<f32> {
    if axis_of == [0, 1, 2] {
        return data;
    }
    let dims = permuted(stored, axis_of);
    let out_stride = [1, dims[0], dims[0] * dims[1]];
    let s = axis_of.map(|a| out_stride[a]);
    let mut out = vec![0.0; data.len()];
    for (row, samples) in data.chunks_exact(stored[0]).enumerate() {
        let base = (row % stored[1]) * s[1] + (row / stored[1]) * s[2];
        for (i0, &v) in samples.iter().enumerate() {
            out[base + i0 * s[0]] = v;
        }
    }
    out
}

/// Quotes text taken from a file for an error message: escaped (so it stays one line) and cut
/// to a readable length.
fn quote(s: &str) -> String {
    const MAX: usize = 40;
    match s.char_indices().nth(MAX) {
        Some((i, _)) => format!("{:?}...", &s[..i]),
        None => format!("{s:?}"),
    }
}

/// [`quote`] for header bytes that may not be UTF-8.
fn quote_bytes(b: &[u8]) -> String {
    quote(&String::from_utf8_lossy(b))
}

#[cfg(test)]
pub(crate) mod test_util {
    use std::io::Write;
    use std::path::PathBuf;

    /// A fresh, empty folder under the system temp dir, unique per process and test.
    pub fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("fvr-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    pub fn gz(b: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(b).unwrap();
        e.finish().unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::{gz, scratch};
    use super::*;

    #[test]
    fn reorder_moves_each_stored_axis_where_it_is_told() {
        // Stored dims (fast..slow) 2,3,4 with values = their stored index.
        let stored = [2, 3, 4];
        let data: Vec<f32> = (0..24).map(|i| i as f32).collect();
        assert_eq!(permuted(stored, [2, 0, 1]), [3, 4, 2]);
        let out = reorder(data, stored, [2, 0, 1]);
        for i2 in 0..4 {
            for i1 in 0..3 {
                for i0 in 0..2 {
                    let v = (i0 + 2 * (i1 + 3 * i2)) as f32; // the stored index
                                                             // out axis 2 <- i0, axis 0 <- i1, axis 1 <- i2
                    let (x, y, z) = (i1, i2, i0);
                    assert_eq!(out[x + 3 * (y + 4 * z)], v);
                }
            }
        }
    }

    #[test]
    fn layout_refuses_zero_overflow_and_budget() {
        let t = SampleType::I16;
        assert!(Layout::new([0, 1, 1], t, 1 << 30)
            .unwrap_err()
            .contains("zero"));
        let big = usize::MAX / 2;
        assert!(Layout::new([big, big, 2], t, u64::MAX).is_err());
        let e = Layout::new([100, 100, 100], t, 1000).unwrap_err();
        assert!(e.contains("over the limit"), "{e}");
        let l = Layout::new([4, 5, 6], SampleType::F64, 1 << 20).unwrap();
        assert_eq!(l.describe(), "4x5x6 float64 (960 bytes)");
        let e = l.slice(&[0u8; 10]).unwrap_err();
        assert_eq!(
            e,
            "header says 4x5x6 float64 (960 bytes) but the data has 10 bytes"
        );
    }

    #[test]
    fn error_display_is_one_line_and_names_the_file() {
        let e = LoadError::new(
            Some(Path::new("ct.nrrd")),
            Some(Format::Nrrd),
            "a\nb".into(),
        );
        assert_eq!(e.to_string(), "ct.nrrd: a b");
        let e = LoadError::new(None, Some(Format::Mrc), "bad".into());
        assert_eq!(e.to_string(), "MRC data: bad");
        assert_eq!(quote("a\"\n"), r#""a\"\n""#);
        assert!(quote(&"x".repeat(100)).ends_with("..."));
    }

    /// One small valid file per reader, for the disk and mutation tests.
    fn samples() -> Vec<(&'static str, Format, Vec<u8>)> {
        let i16s: Vec<u8> = (0..24i16)
            .flat_map(|v| (v * 7 - 50).to_le_bytes())
            .collect();
        let nii = nifti::tests::nii(
            &[4, 3, 2],
            4,
            [0.5, 1.0, 2.0],
            (0.0, 0.0),
            &i16s,
            Endian::Little,
        );
        let mrc = mrc::tests::Mrc::new([4, 3, 2], 1).bytes(&i16s);
        let nrrd = |enc: &str, data: &[u8]| {
            let h = format!(
                "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nendian: little\n\
                 encoding: {enc}\nspace directions: (0.5,0,0) (0,1,0) (0,0,2)\n\n"
            );
            [h.as_bytes(), data].concat()
        };
        let npy = {
            let h = "{'descr': '<i2', 'fortran_order': False, 'shape': (2, 3, 4), }\n";
            let mut v = b"\x93NUMPY\x01\x00".to_vec();
            v.extend((h.len() as u16).to_le_bytes());
            v.extend(h.as_bytes());
            v.extend(&i16s);
            v
        };
        let pdb =
            "ATOM      1  N   ALA A   1       1.000   2.000   3.000  1.00 20.00           N\n\
                   HETATM    2 FE   HEM A   2       2.000   2.500   3.000  0.50 20.00          FE\n\
                   END\n";
        vec![
            ("v.nii", Format::Nifti, nii.clone()),
            ("v.nii.gz", Format::Nifti, gz(&nii)),
            ("v.mrc", Format::Mrc, mrc.clone()),
            ("v.map.gz", Format::Mrc, gz(&mrc)),
            ("v.nrrd", Format::Nrrd, nrrd("raw", &i16s)),
            ("vz.nrrd", Format::Nrrd, nrrd("gzip", &gz(&i16s))),
            ("v.npy", Format::Npy, npy),
            ("v.pdb", Format::Pdb, pdb.as_bytes().to_vec()),
            ("v.ent.gz", Format::Pdb, gz(pdb.as_bytes())),
        ]
    }

    #[test]
    fn every_format_loads_from_disk_by_extension() {
        let dir = scratch("disk");
        for (name, format, bytes) in samples() {
            let p = dir.join(name);
            std::fs::write(&p, &bytes).unwrap();
            let v = load(&p, &LoadOptions::default()).unwrap();
            assert_eq!(v.format, format, "{name}");
            if format != Format::Pdb {
                assert_eq!(v.dims, [4, 3, 2], "{name}");
                assert_eq!(
                    (v.data[0], v.data[23], v.dtype),
                    (-50.0, 111.0, "int16"),
                    "{name}"
                );
            }
            if matches!(format, Format::Nifti | Format::Nrrd) {
                assert_eq!(v.spacing, [0.5, 1.0, 2.0], "{name}");
            }
            // A truncated copy names the file in its one-line error (text PDB has no length).
            if name != "v.pdb" {
                let short = dir.join(format!("short-{name}"));
                std::fs::write(&short, &bytes[..bytes.len() - 3]).unwrap();
                let e = load(&short, &LoadOptions::default())
                    .unwrap_err()
                    .to_string();
                assert!(
                    e.starts_with(&short.display().to_string()) && !e.contains('\n'),
                    "{e}"
                );
            }
        }
        // An explicit raw layout wins over the extension.
        let p = dir.join("scan.img");
        std::fs::write(&p, [1u8, 2, 3, 4]).unwrap();
        let opts = LoadOptions {
            raw: Some(RawSpec {
                dims: [2, 2, 1],
                dtype: SampleType::U8,
                endian: Endian::Little,
                offset: 0,
            }),
            ..LoadOptions::default()
        };
        assert_eq!(load(&p, &opts).unwrap().data, vec![1.0, 2.0, 3.0, 4.0]);
        let pz = dir.join("scan.raw.gz");
        std::fs::write(&pz, gz(&[1, 2, 3, 4])).unwrap();
        assert_eq!(load(&pz, &opts).unwrap().data, vec![1.0, 2.0, 3.0, 4.0]);
        std::fs::write(&pz, gz(&[1, 2, 3, 4, 5])).unwrap();
        let e = load(&pz, &opts).unwrap_err().to_string();
        assert!(e.contains("more than 4 bytes"), "{e}");
        // NRRD compresses inside; a gzipped .nrrd gets told so.
        let nrrd = std::fs::read(dir.join("v.nrrd")).unwrap();
        std::fs::write(dir.join("v.nrrd.gz"), gz(&nrrd)).unwrap();
        let e = load(&dir.join("v.nrrd.gz"), &LoadOptions::default());
        assert!(e.unwrap_err().to_string().contains("compressed as a whole"));
        let e = load(&p, &LoadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("unknown extension"), "{e}");
        let e = load(&dir.join("v.raw"), &LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot read"), "{e}");
        let tiny = LoadOptions {
            max_bytes: 10,
            ..LoadOptions::default()
        };
        let e = load(&dir.join("v.nii"), &tiny).unwrap_err().to_string();
        assert!(e.contains("over the limit of 10"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A poor man's fuzzer: random corruptions of valid files must give errors, never panics.
    #[test]
    fn mutated_files_never_panic() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut rand = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let opts = LoadOptions {
            max_bytes: 1 << 24,
            ..LoadOptions::default()
        };
        for (name, format, bytes) in samples() {
            for _ in 0..1500 {
                let mut b = bytes.clone();
                for _ in 0..1 + rand() % 4 {
                    let at = (rand() as usize) % b.len().max(1);
                    match rand() % 5 {
                        0 => b.truncate(at),
                        1 => b.insert(at.min(b.len()), rand() as u8),
                        2 if !b.is_empty() => b[at] = rand() as u8,
                        3 if at + 4 <= b.len() => {
                            let v = [0u32, u32::MAX, 0x7fff_ffff, 0x8000_0000][rand() as usize % 4];
                            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
                        }
                        _ if !b.is_empty() => b[at] ^= 1 << (rand() % 8),
                        _ => {}
                    }
                }
                let r = std::panic::catch_unwind(|| load_bytes(&b, format, &opts));
                assert!(r.is_ok(), "{name}: panic on input {b:02x?}");
                if let Ok(Err(e)) = r {
                    assert!(!e.to_string().contains('\n'));
                }
            }
        }
    }

    #[test]
    fn extension_picks_the_format() {
        let f = |s: &str| Format::from_path(Path::new(s));
        assert_eq!(f("a/CT.NRRD"), Some(Format::Nrrd));
        assert_eq!(f("x.nhdr"), Some(Format::Nrrd));
        assert_eq!(f("brain.nii.gz"), Some(Format::Nifti));
        assert_eq!(f("emd_1234.map.gz"), Some(Format::Mrc));
        assert_eq!(f("pdb1hpv.ent.gz"), Some(Format::Pdb));
        assert_eq!(f("v.npy"), Some(Format::Npy));
        assert_eq!(f("v.raw"), Some(Format::Raw));
        assert_eq!(f("v.tif"), None);
        assert_eq!(f("noext"), None);
        assert_eq!(f("x.gz"), None);
    }
}
