//! Every crasher the fuzzers found (fuzz/regressions/<target>/<name>), loaded the way its
//! target loads it: each must come back as an error, not a panic and not a volume.
//!
//! Targets: npy, nrrd, nifti, mrc, pdb and raw (`fvr_cli::io::load_bytes` with the fuzz
//! targets' options, 4 MiB budget, 1 Angstrom PDB grid; raw takes its layout from the first 12
//! bytes, as `fuzz/fuzz_targets/raw.rs` does) and transfer_function
//! (`fvr_core::colour::TransferFunction::parse`). A crasher whose bug is not fixed yet gets its
//! own `#[ignore]`d test below, with the reason, instead of living in the directory scan.

use fvr_cli::io::{load_bytes, Endian, Format, LoadOptions, RawSpec, SampleType};
use fvr_core::colour::TransferFunction;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

fn regressions() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions")
}

fn options() -> LoadOptions {
    LoadOptions {
        max_bytes: 4 << 20,
        pdb_resolution: 1.0,
        ..LoadOptions::default()
    }
}

/// What the target does with `bytes`: Ok(description) if it accepted the input.
fn run(target: &str, bytes: &[u8]) -> Result<String, String> {
    let load = |b: &[u8], f: Format, o: &LoadOptions| {
        load_bytes(b, f, o)
            .map(|v| format!("{v:?}"))
            .map_err(|e| e.to_string())
    };
    match target {
        "npy" => load(bytes, Format::Npy, &options()),
        "nrrd" => load(bytes, Format::Nrrd, &options()),
        "nifti" => load(bytes, Format::Nifti, &options()),
        "mrc" => load(bytes, Format::Mrc, &options()),
        "pdb" => load(bytes, Format::Pdb, &options()),
        "raw" => {
            if bytes.len() < 12 {
                return Err("shorter than the layout prefix".into());
            }
            let (h, body) = bytes.split_at(12);
            let types = [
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
            ];
            let d = |i: usize| u16::from_le_bytes([h[i], h[i + 1]]) as usize;
            let spec = RawSpec {
                dims: [d(0), d(2), d(4)],
                dtype: types[h[6] as usize % types.len()],
                endian: if h[7] & 1 == 0 {
                    Endian::Little
                } else {
                    Endian::Big
                },
                offset: u32::from_le_bytes([h[8], h[9], h[10], h[11]]) as u64,
            };
            let opts = LoadOptions {
                raw: Some(spec),
                ..options()
            };
            load(body, Format::Raw, &opts)
        }
        "transfer_function" => {
            let text = std::str::from_utf8(bytes).map_err(|e| e.to_string())?;
            TransferFunction::parse(text)
                .map(|tf| format!("{:?}", tf.points()))
                .map_err(|e| e.to_string())
        }
        other => panic!("fuzz/regressions/{other}: no such target"),
    }
}

fn check(target: &str, path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    match catch_unwind(AssertUnwindSafe(|| run(target, &bytes))) {
        Err(_) => panic!("{}: panicked", path.display()),
        Ok(Ok(v)) => panic!("{}: accepted as {v}", path.display()),
        Ok(Err(e)) => assert!(
            !e.contains('\n'),
            "{}: multi-line error {e:?}",
            path.display()
        ),
    }
}

/// Files with their own ignored test (unfixed bugs) are skipped by the scan.
const UNFIXED: &[&str] = &[];

#[test]
fn every_fixed_crasher_is_an_error() {
    let mut seen = 0;
    for target in std::fs::read_dir(regressions()).unwrap() {
        let dir = target.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        for file in std::fs::read_dir(&dir).unwrap() {
            let path = file.unwrap().path();
            let rel = format!("{name}/{}", path.file_name().unwrap().to_string_lossy());
            if UNFIXED.contains(&rel.as_str()) {
                continue;
            }
            check(&name, &path);
            seen += 1;
        }
    }
    assert!(seen > 0, "no regression files found under fuzz/regressions");
}

#[test]
fn transfer_function_emission_overflow() {
    // '-1 2e38 1 1 2000': colour times opacity is inf in f32 (fixed in fvr-core's colour.rs).
    check(
        "transfer_function",
        &regressions().join("transfer_function/emission-overflow"),
    );
}
