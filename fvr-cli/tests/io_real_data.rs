//! The readers on the real files in shared/data, and the writers through the public API.
//!
//! Reference values for the CT head were computed independently (Python's gzip and array
//! modules on the same file). shared/ sits beside the repository (`../shared` from its root);
//! `FVR_SHARED` can point elsewhere.

use fvr_cli::io::{load, load_bytes, write_npy_f32, write_png, Format, LoadOptions};
use std::path::PathBuf;
use std::time::Instant;

fn shared(file: &str) -> PathBuf {
    let base = std::env::var_os("FVR_SHARED").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
        PathBuf::from,
    );
    let p = base.join("data").join(file);
    assert!(p.exists(), "{} is missing; set FVR_SHARED", p.display());
    p
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fvr-io-real-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn ct_head_nrrd() {
    let t = Instant::now();
    let v = load(&shared("ct_head.nrrd"), &LoadOptions::default()).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let (lo, hi) = v.range();
    println!(
        "ct_head.nrrd: dims {:?} {} spacing {:?} range [{lo}, {hi}] in {ms:.0} ms",
        v.dims, v.dtype, v.spacing
    );
    assert_eq!(v.format, Format::Nrrd);
    assert_eq!(v.dims, [256, 256, 108]);
    assert_eq!(v.dtype, "int16");
    assert_eq!(v.spacing, [0.9570312, 0.9570312, 1.5]);
    assert_eq!((lo, hi), (-1024.0, 2986.0));
    assert_eq!((v.data[0], v.data[12345]), (-998.0, -883.0));
    let mean = v.data.iter().map(|&x| x as f64).sum::<f64>() / v.data.len() as f64;
    assert!((mean - -585.9552803039551).abs() < 1e-9, "{mean}");
}

#[test]
fn ct_head_refuses_a_byte_budget_below_its_size() {
    let bytes = std::fs::read(shared("ct_head.nrrd")).unwrap();
    let opts = LoadOptions {
        max_bytes: 256 * 256 * 108 * 4 - 1,
        ..LoadOptions::default()
    };
    let e = load_bytes(&bytes, Format::Nrrd, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("over the limit"), "{e}");
    // Cut inside the gzip stream: an error, not a short volume.
    let e = load_bytes(
        &bytes[..bytes.len() / 2],
        Format::Nrrd,
        &LoadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    println!("half of ct_head.nrrd: {e}");
    assert!(e.starts_with("NRRD data: ") && e.contains("gzip"), "{e}");
}

#[test]
fn hiv_protease_pdb() {
    let t = Instant::now();
    let v = load(&shared("1hpv.pdb"), &LoadOptions::default()).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let (lo, hi) = v.range();
    println!(
        "1hpv.pdb: grid {:?} spacing {:?} density range [{lo}, {hi}] e/Å³ in {ms:.0} ms",
        v.dims, v.spacing
    );
    assert_eq!(
        (v.format, v.dtype, v.spacing),
        (Format::Pdb, "float32", [1.0; 3])
    );
    // Atom extents + 2 × (4σ_max + h), σ_max = sqrt(0.9² + 1) for sulphur.
    assert_eq!(v.dims, [58, 50, 67]);
    // 1631 atoms, C/N/O/S weighted by occupancy: 10851 electrons.
    let electrons: f64 = v.data.iter().map(|&x| x as f64).sum();
    assert!((electrons / 10851.0 - 1.0).abs() < 1e-3, "{electrons}");
    assert!(lo >= 0.0);
    let [nx, ny, nz] = v.dims;
    let border = (0..v.data.len())
        .filter(|i| {
            let (x, y, z) = (i % nx, i / nx % ny, i / (nx * ny));
            x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1
        })
        .map(|i| v.data[i])
        .fold(0.0, f32::max);
    assert!(border < 1e-3 * hi, "border {border} vs peak {hi}");
    // Half the voxel size: eight times the voxels, the same electrons.
    let fine = LoadOptions {
        pdb_resolution: 0.5,
        ..LoadOptions::default()
    };
    let v = load(&shared("1hpv.pdb"), &fine).unwrap();
    let electrons: f64 = v.data.iter().map(|&x| x as f64).sum::<f64>() * 0.125;
    println!("1hpv.pdb at 0.5 Å: grid {:?}", v.dims);
    assert!((electrons / 10851.0 - 1.0).abs() < 1e-3, "{electrons}");
}

#[test]
fn writers_round_trip_and_leave_no_partial_files() {
    let dir = scratch("writers");
    let img: Vec<f32> = (0..4 * 5 * 3).map(|i| i as f32 / 59.0).collect();
    let npy = dir.join("img.npy");
    write_npy_f32(&npy, &[4, 5, 3], &img).unwrap();
    let v = load(&npy, &LoadOptions::default()).unwrap();
    assert_eq!((v.dims, &v.data), ([3, 5, 4], &img));
    let png = dir.join("img.png");
    write_png(&png, 5, 4, 3, 8, &img).unwrap();
    assert!(std::fs::read(&png)
        .unwrap()
        .starts_with(b"\x89PNG\r\n\x1a\n"));
    // Bad arguments fail before anything is created.
    assert!(write_npy_f32(&dir.join("bad.npy"), &[7, 7], &img).is_err());
    assert!(write_png(&dir.join("bad.png"), 5, 4, 2, 8, &img).is_err());
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["img.npy", "img.png"]);
    // A folder that does not exist: an error, and still nothing partial anywhere.
    assert!(write_png(&dir.join("missing/x.png"), 5, 4, 3, 8, &img).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
