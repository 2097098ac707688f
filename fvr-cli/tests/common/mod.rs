//! Helpers for the command-line tests: run the real `fvr` binary, write small volumes in every
//! format from the specs (independently of the readers), read images back.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The outcome of one `fvr` run.
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// Asserts success and returns stdout.
    pub fn ok(&self) -> &str {
        assert_eq!(self.code, 0, "fvr failed: {}", self.stderr);
        &self.stdout
    }

    /// The JSON report (the run must have used --json).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(self.ok()).expect("JSON report")
    }
}

pub fn fvr<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out: Output = Command::new(env!("CARGO_BIN_EXE_fvr"))
        .args(args)
        .output()
        .expect("run fvr");
    Run {
        // A signal (no code) counts as a crash.
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A fresh, empty folder unique to this process and test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fvr-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The file names in a folder, sorted.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `../shared/data/<file>` (or `$FVR_SHARED/data/<file>`).
pub fn shared(file: &str) -> PathBuf {
    let base = std::env::var_os("FVR_SHARED").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
        PathBuf::from,
    );
    let p = base.join("data").join(file);
    assert!(p.exists(), "{} is missing; set FVR_SHARED", p.display());
    p
}

pub fn gz(b: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(b).unwrap();
    e.finish().unwrap()
}

/// An NPY file (format 1.0): `descr` as NumPy writes it (`<i2`, `>f8`, `|u1`, ...), C order,
/// shape (nz, ny, nx) for a volume of dims [nx, ny, nz].
pub fn npy(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let mut h = format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': ({}), }}",
        dims.join(", ")
    );
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend((h.len() as u16).to_le_bytes());
    v.extend(h.as_bytes());
    v.extend(data);
    v
}

/// An NRRD file with an attached header; `encoding` is `raw` or `gzip`.
pub fn nrrd(ty: &str, dims: [usize; 3], spacing: [f64; 3], encoding: &str, data: &[u8]) -> Vec<u8> {
    let h = format!(
        "NRRD0004\n# written by the fvr-cli tests\ntype: {ty}\ndimension: 3\nsizes: {} {} {}\n\
         endian: little\nencoding: {encoding}\nspace dimension: 3\n\
         space directions: ({},0,0) (0,{},0) (0,0,{})\n\n",
        dims[0], dims[1], dims[2], spacing[0], spacing[1], spacing[2]
    );
    let body = if encoding == "gzip" {
        gz(data)
    } else {
        data.to_vec()
    };
    [h.into_bytes(), body].concat()
}

/// A single-file NIfTI-1 image (little-endian), data at byte 352.
pub fn nifti(
    dims: [usize; 3],
    datatype: i16,
    bitpix: i16,
    pixdim: [f32; 3],
    data: &[u8],
) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    let mut put = |at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
    put(0, &348i32.to_le_bytes());
    put(40, &3i16.to_le_bytes());
    for (i, d) in dims.iter().enumerate() {
        put(42 + 2 * i, &(*d as i16).to_le_bytes());
    }
    for i in 3..7 {
        put(42 + 2 * i, &1i16.to_le_bytes());
    }
    put(70, &datatype.to_le_bytes());
    put(72, &bitpix.to_le_bytes());
    put(76, &1f32.to_le_bytes());
    for (i, p) in pixdim.iter().enumerate() {
        put(80 + 4 * i, &p.to_le_bytes());
    }
    put(108, &352f32.to_le_bytes());
    put(112, &0f32.to_le_bytes()); // scl_slope 0: no scaling
    put(344, b"n+1\0");
    [h, data.to_vec()].concat()
}

/// An MRC2014 map (little-endian), unit voxels, columns = x.
pub fn mrc(dims: [usize; 3], mode: i32, data: &[u8]) -> Vec<u8> {
    let mut h = vec![0u8; 1024];
    let mut put = |at: usize, b: [u8; 4]| h[at..at + 4].copy_from_slice(&b);
    for (i, &n) in dims.iter().enumerate() {
        put(4 * i, (n as i32).to_le_bytes());
        put(28 + 4 * i, (n as i32).to_le_bytes());
        put(40 + 4 * i, (n as f32).to_le_bytes());
        put(64 + 4 * i, (i as i32 + 1).to_le_bytes());
    }
    put(12, mode.to_le_bytes());
    h[208..212].copy_from_slice(b"MAP ");
    h[212..214].copy_from_slice(&[0x44, 0x44]);
    [h, data.to_vec()].concat()
}

/// Reads a float32 (H, W) image written by `fvr render --out X.npy`: (width, height, pixels).
pub fn read_image(path: &Path) -> (usize, usize, Vec<f32>) {
    let v = fvr_cli::io::load(path, &fvr_cli::io::LoadOptions::default()).unwrap();
    assert_eq!(v.dtype, "float32");
    assert_eq!(v.dims[2], 1, "an image is 2-D");
    (v.dims[0], v.dims[1], v.data)
}

/// Decodes a grey PNG: (width, height, bit depth, samples).
pub fn read_png(path: &Path) -> (usize, usize, u8, Vec<u16>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Grayscale);
    let bits = match info.bit_depth {
        png::BitDepth::Eight => 8,
        png::BitDepth::Sixteen => 16,
        b => panic!("bit depth {b:?}"),
    };
    let px = if bits == 8 {
        buf[..info.buffer_size()]
            .iter()
            .map(|&b| b as u16)
            .collect()
    } else {
        buf[..info.buffer_size()]
            .chunks_exact(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect()
    };
    (info.width as usize, info.height as usize, bits, px)
}

/// Relative L2 distance |a - b| / |b|.
pub fn rel_l2(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let (mut e, mut r) = (0.0f64, 0.0f64);
    for (&x, &y) in a.iter().zip(b) {
        e += (x as f64 - y as f64).powi(2);
        r += (y as f64).powi(2);
    }
    (e / r).sqrt()
}

/// A JSON array of numbers as `[f64; 3]`.
pub fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

pub fn arg_vec(v: [f64; 3]) -> String {
    format!("{},{},{}", v[0], v[1], v[2])
}

/// Reads a float32 (H, W, 3) colour image written by `fvr`: (width, height, interleaved RGB).
/// Checks the header's shape too.
pub fn read_rgb(path: &Path) -> (usize, usize, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let header = String::from_utf8_lossy(&bytes[10..bytes.len().min(128)]).into_owned();
    let v = fvr_cli::io::load(path, &fvr_cli::io::LoadOptions::default()).unwrap();
    assert_eq!(v.dtype, "float32");
    // (H, W, 3) in C order is a "volume" of nx = 3, ny = W, nz = H.
    assert_eq!(v.dims[0], 3, "an RGB image is (H, W, 3)");
    let (w, h) = (v.dims[1], v.dims[2]);
    assert!(
        header.contains(&format!("'shape': ({h}, {w}, 3)")),
        "{header}"
    );
    (w, h, v.data)
}

/// Decodes an RGB PNG: (width, height, bit depth, interleaved samples).
pub fn read_png_rgb(path: &Path) -> (usize, usize, u8, Vec<u16>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let bits = match info.bit_depth {
        png::BitDepth::Eight => 8,
        png::BitDepth::Sixteen => 16,
        b => panic!("bit depth {b:?}"),
    };
    let px = if bits == 8 {
        buf[..info.buffer_size()]
            .iter()
            .map(|&b| b as u16)
            .collect()
    } else {
        buf[..info.buffer_size()]
            .chunks_exact(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect()
    };
    (info.width as usize, info.height as usize, bits, px)
}

/// One channel (0 = R) of an interleaved RGB image.
pub fn channel(rgb: &[f32], c: usize) -> Vec<f32> {
    rgb.iter().skip(c).step_by(3).copied().collect()
}

/// Runs `fvr` with string arguments.
pub fn fvr_s(args: &[String]) -> Run {
    fvr(args)
}
