//! PDB atomic models (`.pdb`, `.ent`, optionally gzip-compressed) turned into a density grid.
//!
//! Follows the wwPDB format v3.3 coordinate section: fixed columns of `ATOM` and `HETATM`
//! records (x, y, z in columns 31–54, occupancy 55–60, element 77–78). In: the text. Out: a
//! [`Volume`] sampling a sum of 3-D Gaussians, one per atom, in electrons per Å³, with voxel
//! size `h = LoadOptions::pdb_resolution` Å (the spacing of the result) and `dtype "float32"`.
//!
//! Each atom is a normalised Gaussian with weight `Z × occupancy` and width
//! `σ = sqrt((r/2)² + h²)`: `r/2` gives the atom its size (`r` its Bondi van der Waals radius;
//! see [`BONDI_RADII`], 2.0 Å for elements Bondi does not list), and the `h` term is an
//! anti-alias blur that keeps σ ≥ one voxel, so the samples are close to band-limited as the
//! renderer's model assumes (the Gaussian's spectrum is below 0.7 % at Nyquist). A Gaussian is
//! evaluated out to 4σ, and the grid extends 4σ_max + h beyond the outermost atoms, so the
//! border is ~0 (below 3.4e-4 of an atom's peak); the atoms' bounding box is centred in it.
//!
//! [`read_weighted`] gives several grids of one model at once, each atom weighted per grid (the
//! CPK-coloured emission of `--scene molecule:FILE`); the plain reader is its electron density.
//!
//! Element from columns 77–78; when blank (or digits, as in old files that number their lines
//! in columns 73–80), from the atom name by the PDB convention (the name
//! is left-aligned in column 13 only for two-letter elements; those are recognised in HETATM
//! records, as ATOM records of standard residues only hold one-letter elements). Only the first
//! MODEL is read; reading stops at `END`. An unknown element, unparsable coordinates or a file
//! with no atoms is an error.

use super::input::{is_gzip, Input};
use super::{quote, quote_bytes, Format, Layout, LoadOptions, SampleType, Volume};
use std::borrow::Cow;

/// Elements by atomic number (index + 1).
const SYMBOLS: [&str; 103] = [
    "H", "He", "Li", "Be", "B", "C", "N", "O", "F", "Ne", "Na", "Mg", "Al", "Si", "P", "S", "Cl",
    "Ar", "K", "Ca", "Sc", "Ti", "V", "Cr", "Mn", "Fe", "Co", "Ni", "Cu", "Zn", "Ga", "Ge", "As",
    "Se", "Br", "Kr", "Rb", "Sr", "Y", "Zr", "Nb", "Mo", "Tc", "Ru", "Rh", "Pd", "Ag", "Cd", "In",
    "Sn", "Sb", "Te", "I", "Xe", "Cs", "Ba", "La", "Ce", "Pr", "Nd", "Pm", "Sm", "Eu", "Gd", "Tb",
    "Dy", "Ho", "Er", "Tm", "Yb", "Lu", "Hf", "Ta", "W", "Re", "Os", "Ir", "Pt", "Au", "Hg", "Tl",
    "Pb", "Bi", "Po", "At", "Rn", "Fr", "Ra", "Ac", "Th", "Pa", "U", "Np", "Pu", "Am", "Cm", "Bk",
    "Cf", "Es", "Fm", "Md", "No", "Lr",
];

/// Van der Waals radii in Å from A. Bondi, J. Phys. Chem. 68, 441 (1964).
pub const BONDI_RADII: [(&str, f64); 38] = [
    ("H", 1.20),
    ("He", 1.40),
    ("Li", 1.82),
    ("C", 1.70),
    ("N", 1.55),
    ("O", 1.52),
    ("F", 1.47),
    ("Ne", 1.54),
    ("Na", 2.27),
    ("Mg", 1.73),
    ("Si", 2.10),
    ("P", 1.80),
    ("S", 1.80),
    ("Cl", 1.75),
    ("Ar", 1.88),
    ("K", 2.75),
    ("Ni", 1.63),
    ("Cu", 1.40),
    ("Zn", 1.39),
    ("Ga", 1.87),
    ("As", 1.85),
    ("Se", 1.90),
    ("Br", 1.85),
    ("Kr", 2.02),
    ("Pd", 1.63),
    ("Ag", 1.72),
    ("Cd", 1.58),
    ("In", 1.93),
    ("Sn", 2.17),
    ("Te", 2.06),
    ("I", 1.98),
    ("Xe", 2.16),
    ("Pt", 1.72),
    ("Au", 1.66),
    ("Hg", 1.55),
    ("Tl", 1.96),
    ("Pb", 2.02),
    ("U", 1.86),
];
const DEFAULT_RADIUS: f64 = 2.0;
/// Gaussians are cut off, and the grid padded, at this many σ.
const CUTOFF_SIGMAS: f64 = 4.0;

/// One atom of a model, as the density grid uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Atom {
    /// Position in Å.
    pub pos: [f64; 3],
    /// Atomic number Z.
    pub element: u32,
    /// Occupancy (1 when the file leaves it blank).
    pub occupancy: f64,
    /// Van der Waals radius in Å ([`BONDI_RADII`], or 2.0).
    pub radius: f64,
}

impl Atom {
    /// The element symbol, e.g. `"C"`, `"Fe"`.
    pub fn symbol(&self) -> &'static str {
        SYMBOLS[(self.element as usize).clamp(1, SYMBOLS.len()) - 1]
    }
}

/// `K` density grids of one model on one lattice: channel k samples
/// `sum_atoms weight_k(atom) g_atom`, `g_atom` the atom's normalised Gaussian.
#[derive(Clone, Debug, PartialEq)]
pub struct Densities<const K: usize> {
    /// `[nx, ny, nz]`, x fastest.
    pub dims: [usize; 3],
    /// Voxel size in Å (the same along every axis).
    pub voxel: f64,
    /// The grids.
    pub channels: [Vec<f32>; K],
    /// Atoms read.
    pub atoms: usize,
}

pub(super) fn read(bytes: &[u8], opts: &LoadOptions) -> Result<Volume, String> {
    // Electrons: each atom weighs Z times its occupancy.
    let d = read_weighted(bytes, opts, |a: &Atom| [a.element as f64 * a.occupancy])?;
    let [grid] = d.channels;
    Ok(Volume {
        dims: d.dims,
        spacing: [d.voxel; 3],
        data: grid,
        format: Format::Pdb,
        dtype: SampleType::F32.name(),
    })
}

/// The text of a PDB file (inflated when gzip-compressed) as `K` density grids, atom `a`
/// weighing `weight(a)[k]` in grid k (the module's Gaussians, grid and cut-off for all).
pub fn read_weighted<const K: usize>(
    bytes: &[u8],
    opts: &LoadOptions,
    weight: impl Fn(&Atom) -> [f64; K],
) -> Result<Densities<K>, String> {
    let h = opts.pdb_resolution;
    if !(h.is_finite() && h > 0.0) {
        return Err(format!(
            "pdb_resolution must be a positive voxel size in Å, not {h}"
        ));
    }
    let text: Cow<[u8]> = if is_gzip(bytes) {
        // Text has no declared size, so the byte budget is the limit.
        let limit = usize::try_from(opts.max_bytes).unwrap_or(usize::MAX);
        let mut input = Input::new(bytes, true);
        Cow::Owned(input.upto(limit, "LoadOptions::max_bytes")?.to_vec())
    } else {
        Cow::Borrowed(bytes)
    };
    let atoms = parse_atoms(&text)?;
    if atoms.is_empty() {
        return Err("no ATOM or HETATM records".into());
    }

    let sigma = |a: &Atom| ((a.radius / 2.0).powi(2) + h * h).sqrt();
    let sigma_max = atoms.iter().map(sigma).fold(0.0, f64::max);
    let pad = CUTOFF_SIGMAS * sigma_max + h;
    let mut dims = [0usize; 3];
    let mut origin = [0.0; 3];
    for axis in 0..3 {
        let (lo, hi) = atoms.iter().fold((f64::MAX, f64::MIN), |(lo, hi), a| {
            (lo.min(a.pos[axis]), hi.max(a.pos[axis]))
        });
        let intervals = ((hi - lo + 2.0 * pad) / h).ceil();
        // Far beyond any byte budget; the check keeps the conversion below exact.
        if intervals > 1e12 {
            return Err(format!(
                "the atoms span {:.0} Å along {}; at {h} Å per voxel that grid is too large",
                hi - lo,
                ["x", "y", "z"][axis]
            ));
        }
        dims[axis] = intervals as usize + 1;
        origin[axis] = (lo + hi) / 2.0 - (dims[axis] - 1) as f64 / 2.0 * h;
    }
    // K grids share the budget.
    Layout::new(dims, SampleType::F32, opts.max_bytes / K.max(1) as u64)
        .map_err(|e| format!("density grid: {e} (pdb_resolution {h} Å)"))?;

    let [nx, ny, _] = dims;
    let mut grids: [Vec<f32>; K] = std::array::from_fn(|_| vec![0f32; dims.iter().product()]);
    for atom in &atoms {
        let s = sigma(atom);
        let norm = (2.0 * std::f64::consts::PI).powf(1.5) * s.powi(3);
        let [wx, wy, wz] = [0, 1, 2].map(|axis| {
            let c = (atom.pos[axis] - origin[axis]) / h;
            let r = CUTOFF_SIGMAS * s / h;
            let first = (c - r).ceil().max(0.0) as usize;
            let last = ((c + r).floor() as usize).min(dims[axis] - 1);
            let w: Vec<f32> = (first..=last)
                .map(|i| {
                    let d = (i as f64 - c) * h;
                    (-d * d / (2.0 * s * s)).exp() as f32
                })
                .collect();
            (first, w)
        });
        for (grid, weight) in grids.iter_mut().zip(weight(atom)) {
            if weight == 0.0 {
                continue;
            }
            let amplitude = (weight / norm) as f32;
            for (k, &fz) in wz.1.iter().enumerate() {
                let fz = fz * amplitude;
                for (j, &fy) in wy.1.iter().enumerate() {
                    let row = nx * (wy.0 + j + ny * (wz.0 + k)) + wx.0;
                    for (v, &fx) in grid[row..row + wx.1.len()].iter_mut().zip(&wx.1) {
                        *v += fz * fy * fx;
                    }
                }
            }
        }
    }
    Ok(Densities {
        dims,
        voxel: h,
        channels: grids,
        atoms: atoms.len(),
    })
}

fn parse_atoms(text: &[u8]) -> Result<Vec<Atom>, String> {
    let mut atoms = Vec::new();
    for (i, line) in text.split(|&b| b == b'\n').enumerate() {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        let n = i + 1;
        let record = line.get(..6).unwrap_or(line).trim_ascii_end();
        match record {
            b"ATOM" | b"HETATM" => atoms.push(parse_atom(line, record == b"HETATM", n)?),
            // Only the first model of an ensemble; the others would overlap it.
            b"ENDMDL" | b"END" => break,
            _ => {}
        }
    }
    Ok(atoms)
}

fn parse_atom(line: &[u8], hetatm: bool, n: usize) -> Result<Atom, String> {
    let col = |a: usize, b: usize| {
        let bytes = line.get(a..b.min(line.len())).unwrap_or(b"");
        std::str::from_utf8(bytes)
            .map(str::trim)
            .map_err(|_| format!("line {n}: columns {}-{b} are not text", a + 1))
    };
    if line.len() < 54 {
        return Err(format!(
            "line {n}: the atom record has {} columns, too short for coordinates (31-54)",
            line.len()
        ));
    }
    let mut pos = [0.0; 3];
    for (axis, p) in pos.iter_mut().enumerate() {
        let (a, b) = (30 + 8 * axis, 38 + 8 * axis);
        let s = col(a, b)?;
        *p = s
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                format!(
                    "line {n}: {} coordinate {} (columns {}-{b}) is not a number",
                    ["x", "y", "z"][axis],
                    quote(s),
                    a + 1
                )
            })?;
    }
    let occ = col(54, 60)?;
    let occupancy = if occ.is_empty() {
        1.0
    } else {
        occ.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| format!("line {n}: occupancy {} is not a number >= 0", quote(occ)))?
    };
    let symbol = col(76, 78)?;
    // Pre-1996 files keep a sequence number in columns 73-80; digits there are no element.
    let (z, radius) = if symbol.is_empty() || !symbol.bytes().all(|c| c.is_ascii_alphabetic()) {
        element_from_name(&line[12..16], hetatm)
    } else {
        element(symbol)
    }
    .ok_or_else(|| {
        format!(
            "line {n}: unknown element (columns 77-78 {}, atom name {})",
            quote(symbol),
            quote_bytes(&line[12..16])
        )
    })?;
    Ok(Atom {
        pos,
        element: z,
        occupancy,
        radius,
    })
}

/// Atomic number and radius of an element symbol, any case (`D`, deuterium, counts as H).
fn element(symbol: &str) -> Option<(u32, f64)> {
    let symbol = if symbol.eq_ignore_ascii_case("D") {
        "H"
    } else {
        symbol
    };
    let z = SYMBOLS
        .iter()
        .position(|s| s.eq_ignore_ascii_case(symbol))?;
    let sym = SYMBOLS[z];
    let radius = BONDI_RADII
        .iter()
        .find(|(s, _)| *s == sym)
        .map_or(DEFAULT_RADIUS, |&(_, r)| r);
    Some((z as u32 + 1, radius))
}

/// The PDB convention for columns 13–16: a one-letter element sits in column 14 (column 13 is
/// blank or a digit); a two-letter one starts in column 13.
fn element_from_name(name: &[u8], hetatm: bool) -> Option<(u32, f64)> {
    let letter = |c: u8| c.is_ascii_alphabetic().then_some(c as char);
    if name[0] == b' ' || name[0].is_ascii_digit() {
        return element(&letter(name[1])?.to_string());
    }
    if hetatm {
        if let (Some(a), Some(b)) = (letter(name[0]), letter(name[1])) {
            if let Some(e) = element(&format!("{a}{b}")) {
                return Some(e);
            }
        }
    }
    element(&letter(name[0])?.to_string())
}

#[cfg(test)]
mod tests {
    use super::super::load_bytes;
    use super::*;

    fn atom(rec: &str, name: &str, xyz: [f64; 3], occ: &str, elem: &str) -> String {
        format!(
            "{rec:<6}{:>5} {name:<4} ALA A   1    {:>8.3}{:>8.3}{:>8.3}{occ:>6}{:>6}          {elem:>2}\n",
            1, xyz[0], xyz[1], xyz[2], "20.00"
        )
    }

    fn load(text: &str, h: f64) -> Result<Volume, String> {
        let opts = LoadOptions {
            pdb_resolution: h,
            max_bytes: 64 << 20,
            ..LoadOptions::default()
        };
        load_bytes(text.as_bytes(), Format::Pdb, &opts).map_err(|e| e.to_string())
    }

    #[test]
    fn one_atom_integrates_to_its_atomic_number() {
        let v = load(&atom("ATOM", " CA ", [1.0, 2.0, 3.0], "1.00", "C"), 0.5).unwrap();
        let sum: f64 = v.data.iter().map(|&x| x as f64).sum::<f64>() * 0.125;
        // The 4σ cut-off loses ~4e-4 of the mass.
        assert!((sum - 6.0).abs() < 6e-3, "{sum}");
        assert_eq!(
            (v.spacing, v.format, v.dtype),
            ([0.5; 3], Format::Pdb, "float32")
        );
        // Peak in the centre, ~0 on the border.
        let [nx, ny, nz] = v.dims;
        let peak = v.data.iter().cloned().fold(0.0, f32::max);
        assert_eq!(v.data[nx / 2 + nx * (ny / 2 + ny * (nz / 2))], peak);
        let border = (0..nx * ny).map(|i| v.data[i]).fold(0.0, f32::max);
        assert!(border < 1e-3 * peak, "{border} vs {peak}");
    }

    #[test]
    fn elements_from_columns_and_names() {
        assert_eq!(SYMBOLS[5], "C");
        assert_eq!(SYMBOLS[25], "Fe");
        assert_eq!(SYMBOLS[91], "U");
        let e = |name: &str, het| element_from_name(name.as_bytes(), het).map(|e| e.0);
        assert_eq!(e(" CA ", false), Some(6));
        assert_eq!(e("CA  ", true), Some(20));
        assert_eq!(e("FE  ", true), Some(26));
        assert_eq!(e("C10 ", true), Some(6));
        assert_eq!(e("1HG1", false), Some(1));
        assert_eq!(e("HG21", false), Some(1));
        assert_eq!(element("se"), Some((34, 1.90)));
        assert_eq!(element("D"), Some((1, 1.20)));
        assert_eq!(element("Ca"), Some((20, DEFAULT_RADIUS)));
        assert_eq!(element("Xx"), None);
        // Occupancy weights, and a second model is ignored.
        let one = atom("HETATM", "ZN  ", [0.0; 3], "0.50", "");
        let text = format!("MODEL 1\n{one}ENDMDL\nMODEL 2\n{one}ENDMDL\n");
        let v = load(&text, 1.0).unwrap();
        let sum: f64 = v.data.iter().map(|&x| x as f64).sum();
        assert!((sum - 15.0).abs() < 1e-2, "{sum}");
    }

    #[test]
    fn hostile_models_are_errors() {
        let a = atom("ATOM", " N  ", [0.0; 3], "1.00", "N");
        let far = atom("ATOM", " N  ", [999.0, -999.0, 999.0], "1.00", "N");
        let cases = [
            ("HEADER    nothing here\nEND\n".to_string(), 1.0, "no ATOM"),
            (a.clone(), 0.0, "positive voxel size"),
            (a.clone(), f64::NAN, "positive voxel size"),
            (a[..40].to_string(), 1.0, "too short"),
            ("ATOM\n".to_string(), 1.0, "too short"),
            (
                a.replace("   0.000  1.00", "     nan  1.00"),
                1.0,
                "z coordinate \"nan\"",
            ),
            (
                a.replace("   0.000  1.00", "   1e999  1.00"),
                1.0,
                "not a number",
            ),
            (
                a.replace("   0.000  1.00", "  0.0.0   1.00"),
                1.0,
                "columns 47-54",
            ),
            (a.replace("1.00", "-1.0"), 1.0, "occupancy"),
            (a.replace(" N\n", "Qq\n"), 1.0, "unknown element"),
            (format!("{a}{far}"), 1.0, "over the limit"),
            (format!("{a}{far}"), 1e-9, "too large"),
        ];
        for (text, h, want) in cases {
            let e = load(&text, h).unwrap_err();
            assert!(
                e.starts_with("PDB data: ") && e.contains(want),
                "{want}: {e}"
            );
        }
        let bad = [a.as_bytes(), b"ATOM  \xff\xff\n"].concat();
        let e = load_bytes(&bad, Format::Pdb, &LoadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
