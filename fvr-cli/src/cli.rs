//! The command line: clap structures and the parsers of their values.
//!
//! Only syntax is checked here (three numbers, `WxH`, a known kernel name); what the values mean
//! (a zero view, an up hint parallel to it, a zero size) is checked by [`crate::validate`], so
//! those errors can name the flag and its value the way the user wrote them.
//!
//! The options every renderer shares live in [`RenderOpts`], flattened into `render` and
//! `turntable`; options planned for later ([`PlannedOpts`]: depth cues, transfer functions,
//! lighting, precision, backends, threads) are parsed already, hidden from `--help`, and refused
//! with a one-line error until they are implemented, so they land in one place.

use crate::io::SampleType;
use clap::{ArgGroup, Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  fvr render --phantom blobs --view 1,1,1 --out blobs.png
  fvr render ct_head.nrrd --view 0,1,0 --window=-300000,-100000 --out head.png
  fvr render ct_head.nrrd --view 0,0,1 --tolerance 1e-5 --out head.npy --json
  fvr render scan.raw --dims 256,256,108 --type int16 --endian big --view 1,0,0 --out s.png
  fvr info ct_head.nrrd
  fvr turntable ct_head.nrrd --axis 0,0,1 --frames 36 --apng head_turn.png

The image is the line integral I(b) of DESIGN.md section 2: one pixel per voxel, volume centred
on the origin, row 0 at the top. Exit status: 0 ok, 2 bad usage or input, 1 internal failure.";

/// fvr: Fourier volume rendering (X-ray images of volumes).
#[derive(Parser, Debug)]
#[command(
    name = "fvr",
    version,
    about = "Fourier volume renderer: line-integral (X-ray) images of volumes",
    after_help = EXAMPLES,
    subcommand_required = true,
    propagate_version = true,
    max_term_width = 100
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// No report and no progress bars (errors are still printed)
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// Print the report as JSON on stdout instead of text on stderr
    #[arg(long, global = true)]
    pub json: bool,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render one view to .npy (the exact image) or .png
    #[command(after_help = RENDER_EXAMPLES)]
    Render(RenderCmd),
    /// Describe a volume and the memory a render of it needs
    #[command(after_help = INFO_EXAMPLES)]
    Info(InfoCmd),
    /// Render N views around an axis from one prepared spectrum: PNG frames, APNG or GIF
    #[command(after_help = TURNTABLE_EXAMPLES)]
    Turntable(TurntableCmd),
    /// (planned) the paper's test scenes
    #[command(hide = true)]
    Demo(PlannedCmd),
    /// (planned) timing and accuracy of the stages
    #[command(hide = true)]
    Bench(PlannedCmd),
}

const RENDER_EXAMPLES: &str = "\
Examples:
  fvr render --phantom blobs:96 --view 1,0.5,0.2 --out blobs.png
  fvr render ct_head.nrrd --view 0,1,0 --window=-300000,-100000 --bits 16 --out head.png
  fvr render ct_head.nrrd --view 0,0,1 --spacing ignore --tolerance 1e-5 --out head.npy
  fvr render 1hpv.pdb --pdb-resolution 0.5 --view 1,1,0 --out protease.png
  fvr render scan.raw --dims 256,256,108 --type int16 --endian big --view 1,0,0 --out s.png";

const INFO_EXAMPLES: &str = "\
Examples:
  fvr info ct_head.nrrd
  fvr info brain.nii.gz --json
  fvr info scan.raw --dims 256,256,108 --type uint16";

const TURNTABLE_EXAMPLES: &str = "\
Examples:
  fvr turntable --phantom blobs --frames 24 --gif blobs.gif
  fvr turntable ct_head.nrrd --axis 0,0,1 --frames 36 --elevation 15 --apng head_turn.png
  fvr turntable ct_head.nrrd --axis 0,0,1 --frames 72 --out-dir frames --window=-3e5,-1e5

Frame k looks along the start direction turned by 360*k/N degrees about the axis (right-handed),
tilted by the elevation so the camera sits above the equator; the axis is up on screen. The
start direction is --view (made perpendicular to the axis) or else the coordinate axis least
aligned with it. All frames share one tone map: --window, or the min and max over all frames.";

/// Where the volume comes from (shared by every subcommand).
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Input")]
// Not `required`: clap would print the hidden --scene in every usage line. A missing input is
// reported by `pipeline::check_input` instead.
#[command(group(ArgGroup::new("source").args(["input", "phantom", "scene"])))]
pub struct InputArgs {
    /// Volume file: .npy, .nrrd/.nhdr, .nii[.gz], .mrc/.map/.ccp4/.mrcs/.rec, .pdb/.ent (.gz
    /// accepted), or a headerless file with --dims
    #[arg(value_name = "INPUT")]
    pub input: Option<PathBuf>,
    /// The built-in demo phantom instead of a file: an N^3 volume of 12 Gaussian blobs whose image
    /// is known in closed form (N defaults to 64)
    #[arg(long, value_name = "blobs[:N]", value_parser = parse_phantom)]
    pub phantom: Option<Phantom>,
    /// (planned) a built-in scene: sphere-plane | molecule:FILE.pdb
    #[arg(long, hide = true, value_name = "SCENE", value_parser = parse_scene)]
    pub scene: Option<Scene>,
    /// Headerless input: the size, x fastest
    #[arg(long, value_name = "NX,NY,NZ", value_parser = parse_dims, requires = "sample_type")]
    pub dims: Option<[usize; 3]>,
    /// Headerless input: the sample type (int8, uint8, int16, uint16, int32, uint32, int64,
    /// uint64, float16, float32, float64)
    #[arg(long = "type", value_name = "T", value_parser = parse_sample_type, requires = "dims")]
    pub sample_type: Option<SampleType>,
    /// Headerless input: byte order
    #[arg(long, value_enum, value_name = "little|big", requires = "dims")]
    pub endian: Option<EndianArg>,
    /// Headerless input: bytes to skip before the first sample
    #[arg(long, value_name = "B", requires = "dims")]
    pub offset: Option<u64>,
    /// PDB input: voxel size of the density grid, in Å
    #[arg(long, value_name = "A", default_value_t = 1.0)]
    pub pdb_resolution: f64,
    /// Voxel spacing: `file` renders in physical proportions (anisotropic volumes are resampled
    /// to cubic voxels of the finest spacing), `ignore` in voxel units, or give SX,SY,SZ
    #[arg(long, value_name = "file|ignore|SX,SY,SZ", default_value = "file",
          value_parser = parse_spacing)]
    pub spacing: SpacingArg,
}

/// The options of one rendered image, shared by `render` and `turntable`.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Rendering")]
pub struct RenderOpts {
    /// Up hint on screen [default: 0,1,0, or 0,0,1 for a view along y]
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<[f64; 3]>,
    /// Image size in pixels, one pixel per voxel: WxH or N for NxN [default: the smallest even
    /// square that covers the volume's projection]
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<[usize; 2]>,
    /// Target relative L2 error of the image
    #[arg(
        long,
        value_name = "EPS",
        default_value_t = 1e-3,
        allow_hyphen_values = true
    )]
    pub tolerance: f64,
    /// Oversampling of the padded grid [default: 2, or 1 for trilinear and nearest]
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub sigma: Option<f64>,
    /// Interpolation kernel: auto picks ES or PSWF by the estimate; trilinear and nearest are
    /// the classic, uncorrected baselines
    #[arg(long, value_enum, default_value_t = KernelArg::Auto)]
    pub kernel: KernelArg,
    /// Accept the most accurate plan when the tolerance cannot be reached
    #[arg(long)]
    pub best_effort: bool,
    /// Constant background split off before the transform and added back exactly (DESIGN
    /// section 2): auto = the median of the border voxels
    #[arg(long, value_name = "auto|VALUE", default_value = "auto", value_parser = parse_background,
          allow_hyphen_values = true)]
    pub background: BackgroundArg,
    /// PNG tone map: image values LOW..HIGH map to black..white [default: the image's min..max]
    #[arg(long, value_name = "LOW,HIGH", value_parser = parse_window, allow_hyphen_values = true,
          help_heading = "Output")]
    pub window: Option<[f64; 2]>,
    /// PNG bit depth: 8 or 16 [default: 8]
    #[arg(long, value_name = "8|16", value_parser = parse_bits, help_heading = "Output")]
    pub bits: Option<u8>,
    #[command(flatten)]
    pub planned: PlannedOpts,
}

/// Options reserved for features not implemented yet. They parse, so scripts and the other
/// engineers' work have one place to land, but any value other than the plain renderer's is
/// refused by [`PlannedOpts::refuse_unimplemented`].
#[derive(Args, Debug, Clone)]
pub struct PlannedOpts {
    /// (planned) depth cue: none | linear | exp | taylor:N
    #[arg(long, hide = true, value_name = "CUE", default_value = "none", value_parser = parse_cue)]
    pub cue: Cue,
    /// (planned) homogeneous extinction R per voxel, for the exponential cue
    #[arg(long, hide = true, value_name = "R", allow_hyphen_values = true)]
    pub extinction: Option<f64>,
    /// (planned) transfer function file for colour classification
    #[arg(long, hide = true, value_name = "FILE")]
    pub tf: Option<PathBuf>,
    /// (planned) light direction for shading
    #[arg(long, hide = true, value_name = "X,Y,Z", value_parser = parse_vec3,
          allow_hyphen_values = true)]
    pub light: Option<[f64; 3]>,
    /// (planned) arithmetic of the renderer
    #[arg(long, hide = true, value_enum, default_value_t = Precision::F32)]
    pub precision: Precision,
    /// (planned) which implementation renders
    #[arg(long, hide = true, value_enum, default_value_t = Backend::Core)]
    pub backend: Backend,
    /// (planned) worker threads
    #[arg(long, hide = true, value_name = "T")]
    pub threads: Option<usize>,
}

#[derive(Args, Debug)]
pub struct RenderCmd {
    #[command(flatten)]
    pub input: InputArgs,
    /// View direction (the camera looks along it), in volume axes x, y, z
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true,
          help_heading = "Rendering")]
    pub view: [f64; 3],
    #[command(flatten)]
    pub opts: RenderOpts,
    /// Output: .npy = float32 (H, W), exactly I(b); .png = grey, tone-mapped
    #[arg(short, long, value_name = "OUT", help_heading = "Output")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct InfoCmd {
    #[command(flatten)]
    pub input: InputArgs,
}

#[derive(Args, Debug)]
#[command(group(ArgGroup::new("outputs").required(true).multiple(true)
    .args(["out_dir", "gif", "apng"])))]
pub struct TurntableCmd {
    #[command(flatten)]
    pub input: InputArgs,
    /// Number of frames (views)
    #[arg(long, value_name = "N", help_heading = "Turntable")]
    pub frames: usize,
    /// Rotation axis, shown up on screen
    #[arg(long, value_name = "X,Y,Z", default_value = "0,1,0", value_parser = parse_vec3,
          allow_hyphen_values = true, help_heading = "Turntable")]
    pub axis: [f64; 3],
    /// Camera elevation above the equator, in degrees (-90 < DEG < 90)
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 0.0,
        allow_hyphen_values = true,
        help_heading = "Turntable"
    )]
    pub elevation: f64,
    /// Start direction of the turn [default: the coordinate axis least aligned with --axis]
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true,
          help_heading = "Turntable")]
    pub view: Option<[f64; 3]>,
    /// Frames per second of the animation
    #[arg(
        long,
        value_name = "F",
        default_value_t = 15.0,
        help_heading = "Turntable"
    )]
    pub fps: f64,
    #[command(flatten)]
    pub opts: RenderOpts,
    /// Write numbered frames DIR/frame_000.png, ... (DIR is created if missing)
    #[arg(long, value_name = "DIR", help_heading = "Output")]
    pub out_dir: Option<PathBuf>,
    /// Write an animated GIF (8-bit grey)
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with = "apng",
        help_heading = "Output"
    )]
    pub gif: Option<PathBuf>,
    /// Write an animated PNG (8- or 16-bit grey)
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub apng: Option<PathBuf>,
}

/// Arguments of a planned subcommand, taken as they come.
#[derive(Args, Debug)]
pub struct PlannedCmd {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub args: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phantom {
    /// The demo blobs in an N^3 volume.
    Blobs(usize),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Scene {
    SpherePlane,
    Molecule(PathBuf),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpacingArg {
    /// From the file (1 where it says nothing).
    File,
    /// Unit voxels whatever the file says.
    Ignore,
    /// Given on the command line.
    Given([f64; 3]),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BackgroundArg {
    Auto,
    Value(f32),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum KernelArg {
    Auto,
    Es,
    Pswf,
    Trilinear,
    Nearest,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EndianArg {
    Little,
    Big,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cue {
    None,
    Linear,
    Exp,
    Taylor(u32),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Precision {
    F32,
    Q31,
    Q15,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    Core,
    Simd,
}

impl PlannedOpts {
    /// Refuses every planned option set to something the plain renderer does not already do.
    pub fn refuse_unimplemented(&self) -> Result<(), String> {
        let not_yet = |what: String| Err(format!("{what} is not implemented yet"));
        match self.cue {
            Cue::None => {}
            Cue::Linear => return not_yet("--cue linear (depth cueing)".into()),
            Cue::Exp => return not_yet("--cue exp (depth cueing)".into()),
            Cue::Taylor(n) => return not_yet(format!("--cue taylor:{n} (depth cueing)")),
        }
        if let Some(r) = self.extinction.filter(|&r| r != 0.0) {
            return not_yet(format!("--extinction {r} (depth cueing)"));
        }
        if let Some(tf) = &self.tf {
            return not_yet(format!("--tf {} (transfer functions)", tf.display()));
        }
        if let Some(l) = self.light {
            return not_yet(format!("--light {} (shading)", fmt_vec(l)));
        }
        if self.precision != Precision::F32 {
            return not_yet(format!(
                "--precision {}",
                self.precision.to_possible_value().unwrap().get_name()
            ));
        }
        if self.backend != Backend::Core {
            return not_yet("--backend simd".into());
        }
        match self.threads {
            None | Some(1) => {}
            Some(t) => return not_yet(format!("--threads {t} (fvr-core renders on one thread)")),
        }
        Ok(())
    }
}

/// `1,0.5,-2` for messages: the shortest text that reads back as the same numbers.
pub fn fmt_vec(v: [f64; 3]) -> String {
    format!("{},{},{}", v[0], v[1], v[2])
}

fn numbers<const N: usize>(s: &str, what: &str) -> Result<[f64; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!("expected {what}"));
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .map_err(|_| format!("{p:?} is not a number; expected {what}"))?;
        if !o.is_finite() {
            return Err(format!("{p:?} is not a finite number"));
        }
    }
    Ok(out)
}

pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    numbers::<3>(s, "three numbers X,Y,Z")
}

fn parse_window(s: &str) -> Result<[f64; 2], String> {
    numbers::<2>(s, "two numbers LOW,HIGH")
}

fn count(p: &str, what: &str) -> Result<usize, String> {
    p.trim()
        .parse::<usize>()
        .map_err(|_| format!("{p:?} is not a whole number; expected {what}"))
}

fn parse_size(s: &str) -> Result<[usize; 2], String> {
    let what = "WxH (e.g. 512x384) or N for NxN";
    match s.split_once(['x', 'X']) {
        Some((w, h)) => Ok([count(w, what)?, count(h, what)?]),
        None => {
            let n = count(s, what)?;
            Ok([n, n])
        }
    }
}

fn parse_dims(s: &str) -> Result<[usize; 3], String> {
    let what = "three sizes NX,NY,NZ";
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("expected {what}"));
    }
    let mut d = [0; 3];
    for (o, p) in d.iter_mut().zip(parts) {
        *o = count(p, what)?;
    }
    if d.contains(&0) {
        return Err("every size must be at least 1".into());
    }
    Ok(d)
}

fn parse_sample_type(s: &str) -> Result<SampleType, String> {
    s.parse()
}

fn parse_phantom(s: &str) -> Result<Phantom, String> {
    let (name, n) = match s.split_once(':') {
        Some((name, n)) => (name, Some(n)),
        None => (s, None),
    };
    if name != "blobs" {
        return Err(format!(
            "unknown phantom {name:?}; the one phantom is blobs[:N]"
        ));
    }
    let n = match n {
        None => 64,
        Some(n) => count(n, "blobs:N with N from 2 to 1024")?,
    };
    if !(2..=1024).contains(&n) {
        return Err(format!("N = {n}; it must be from 2 to 1024"));
    }
    Ok(Phantom::Blobs(n))
}

fn parse_scene(s: &str) -> Result<Scene, String> {
    if s == "sphere-plane" {
        return Ok(Scene::SpherePlane);
    }
    match s.strip_prefix("molecule:") {
        Some(f) if !f.is_empty() => Ok(Scene::Molecule(PathBuf::from(f))),
        _ => Err("expected sphere-plane or molecule:FILE.pdb".into()),
    }
}

fn parse_spacing(s: &str) -> Result<SpacingArg, String> {
    match s {
        "file" => Ok(SpacingArg::File),
        "ignore" => Ok(SpacingArg::Ignore),
        _ => {
            let v = numbers::<3>(s, "file, ignore or three spacings SX,SY,SZ")?;
            if v.iter().any(|&x| x <= 0.0) {
                return Err("every spacing must be positive".into());
            }
            Ok(SpacingArg::Given(v))
        }
    }
}

fn parse_background(s: &str) -> Result<BackgroundArg, String> {
    if s == "auto" {
        return Ok(BackgroundArg::Auto);
    }
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number; expected auto or a value"))?;
    let c = v as f32;
    if !c.is_finite() {
        return Err(format!("{s} is not a finite f32 value"));
    }
    Ok(BackgroundArg::Value(c))
}

fn parse_bits(s: &str) -> Result<u8, String> {
    match s {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err("PNG bit depth must be 8 or 16".into()),
    }
}

fn parse_cue(s: &str) -> Result<Cue, String> {
    match s {
        "none" => Ok(Cue::None),
        "linear" => Ok(Cue::Linear),
        "exp" => Ok(Cue::Exp),
        _ => match s.strip_prefix("taylor:").map(str::parse::<u32>) {
            Some(Ok(n)) => Ok(Cue::Taylor(n)),
            _ => Err("expected none, linear, exp or taylor:N".into()),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn value_parsers() {
        assert_eq!(parse_vec3("1, -2,3e-1").unwrap(), [1.0, -2.0, 0.3]);
        assert!(parse_vec3("1,2").is_err());
        assert!(parse_vec3("1,nan,2").is_err());
        assert!(parse_vec3("1,inf,2").is_err());
        assert_eq!(parse_size("640x480").unwrap(), [640, 480]);
        assert_eq!(parse_size("64").unwrap(), [64, 64]);
        assert_eq!(parse_size("0x5").unwrap(), [0, 5]);
        assert!(parse_size("-3x5").is_err());
        assert_eq!(parse_phantom("blobs").unwrap(), Phantom::Blobs(64));
        assert_eq!(parse_phantom("blobs:33").unwrap(), Phantom::Blobs(33));
        assert!(parse_phantom("blobs:1").is_err());
        assert!(parse_phantom("cubes").is_err());
        assert_eq!(parse_spacing("ignore").unwrap(), SpacingArg::Ignore);
        assert_eq!(
            parse_spacing("1,1,2").unwrap(),
            SpacingArg::Given([1.0, 1.0, 2.0])
        );
        assert!(parse_spacing("1,0,2").is_err());
        assert_eq!(
            parse_background("-1024").unwrap(),
            BackgroundArg::Value(-1024.0)
        );
        assert!(parse_background("1e300").is_err());
        assert_eq!(parse_cue("taylor:3").unwrap(), Cue::Taylor(3));
        assert!(parse_cue("taylor:x").is_err());
        assert_eq!(
            parse_scene("molecule:a.pdb").unwrap(),
            Scene::Molecule("a.pdb".into())
        );
        assert_eq!(fmt_vec([0.0, -1.5, 2.0]), "0,-1.5,2");
    }
}
