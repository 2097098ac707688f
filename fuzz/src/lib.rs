//! Shared checks for the fuzz targets: what a successful load must satisfy.
#![forbid(unsafe_code)]

use fvr_cli::io::{load_bytes, Format, LoadOptions, Volume};

/// The decoded-size budget the targets use: small enough that a header claiming a huge volume
/// is refused before anything is allocated, large enough for every seed.
pub const MAX_BYTES: u64 = 4 << 20;

/// Options for the targets: the small budget and a sane PDB grid step (1 Angstrom).
pub fn options() -> LoadOptions {
    LoadOptions {
        max_bytes: MAX_BYTES,
        pdb_resolution: 1.0,
        ..LoadOptions::default()
    }
}

/// Loads `bytes` as `format`; an error must be one line, a volume must be self-consistent.
pub fn check(bytes: &[u8], format: Format, opts: &LoadOptions) {
    match load_bytes(bytes, format, opts) {
        Ok(v) => check_volume(&v, opts),
        Err(e) => {
            let s = e.to_string();
            assert!(!s.contains('\n'), "multi-line error: {s:?}");
        }
    }
}

/// The invariants of a loaded volume (fvr_cli::io's documented contract).
pub fn check_volume(v: &Volume, opts: &LoadOptions) {
    let n = v.dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    assert_eq!(
        n,
        Some(v.data.len()),
        "dims {:?} vs {} samples",
        v.dims,
        v.data.len()
    );
    assert!(v.dims.iter().all(|&d| d > 0), "zero dimension {:?}", v.dims);
    assert!(
        (v.data.len() as u64).saturating_mul(4) <= opts.max_bytes,
        "{} samples exceed max_bytes {}",
        v.data.len(),
        opts.max_bytes
    );
    assert!(v.data.iter().all(|x| x.is_finite()), "non-finite sample");
    assert!(
        v.spacing.iter().all(|s| s.is_finite() && *s > 0.0),
        "bad spacing {:?}",
        v.spacing
    );
}
