//! The command line: clap structures and the parsers of their values.
//!
//! Only syntax is checked here (three numbers, `WxH`, a known kernel name); what the values mean
//! (a zero view, an up hint parallel to it, a zero size) is checked by [`crate::validate`], so
//! those errors can name the flag and its value the way the user wrote them.
//!
//! The options every renderer shares live in [`RenderOpts`], flattened into `render` and
//! `turntable`: among them [`LookOpts`] (depth cue, extinction, shading, transfer function),
//! resolved into fvr-core's cue and light by [`crate::look`], and [`PlannedOpts`] (the engine:
//! precision, backend, threads), whose combinations [`PlannedOpts::check`] decides.

use crate::io::SampleType;
use clap::{ArgGroup, Args, Parser, Subcommand, ValueEnum};
pub use fvr_core::Precision;
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  fvr render --phantom blobs --view 1,1,1 --out blobs.png
  fvr render ct_head.nrrd --view 0,1,0 --window=-300000,-100000 --out head.png
  fvr render ct_head.nrrd --view 0,0,1 --tolerance 1e-5 --out head.npy --json
  fvr render --scene sphere-plane --view 0,0,1 --cue exp --extinction 0.1 --out sp.png
  fvr render ct_head.nrrd --tf examples/ct_bone.tf --view 0,1,0 --extinction 0.01 --out c.png
  fvr info ct_head.nrrd
  fvr turntable ct_head.nrrd --axis 0,0,1 --frames 36 --apng head_turn.png
  fvr demo out/demo

The image is I(b) = integral q(b + tV) w(t) dt of DESIGN.md section 2, with w = 1 (the X-ray
projection) or a depth cue such as exp(-R t): one pixel per voxel, volume centred on the
origin, t = 0 at the centre, row 0 at the top. Exit status: 0 ok, 2 bad usage or input, 1
internal failure.";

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
    /// The paper's test scenes, each beside the spatial ray caster's image of the same view
    #[command(after_help = DEMO_EXAMPLES)]
    Demo(DemoCmd),
    /// Time and measure K views spread over the sphere from one prepared spectrum (JSON with
    /// --json); sweeps tolerances, precisions, backends, threads and N, and draws the
    /// speed-error curve
    #[command(after_help = BENCH_EXAMPLES)]
    Bench(BenchCmd),
}

const RENDER_EXAMPLES: &str = "\
Examples:
  fvr render --phantom blobs:96 --view 1,0.5,0.2 --out blobs.png
  fvr render ct_head.nrrd --view 0,1,0 --window=-300000,-100000 --bits 16 --out head.png
  fvr render ct_head.nrrd --view 0,0,1 --spacing ignore --tolerance 1e-5 --out head.npy
  fvr render 1hpv.pdb --pdb-resolution 0.5 --view 1,1,0 --out protease.png
  fvr render scan.raw --dims 256,256,108 --type int16 --endian big --view 1,0,0 --out s.png
  fvr render --phantom blobs --view 0,0,1 --cue exp --extinction 0.05 --out cued.npy
  fvr render --scene sphere-plane:64 --view 0,0,-1 --extinction 0.094 --bits 16 --out sp.png
  fvr render --scene molecule:1hpv.pdb --view 1,1,0 --extinction 0.05 --out mol.png
  fvr render ct_head.nrrd --tf examples/ct_bone.tf --view 0,1,0 --light 0,-1,1 --out c.png
  fvr render --phantom blobs --view 1,1,1 --precision q15 --cue exp --extinction 0.03 --out q.npy

Depth cues weight each point by w(t), t = V.x its depth from the volume centre (voxels):
  none        w = 1, the X-ray projection
  exp         w = exp(-R t), Deng-Tang, by the complex-shifted slice (the accurate route)
  exp-paper   w = exp(-R t), the paper's widened filter H' = B*H (--paper-width taps)
  taylor:N    w = the order-N Taylor polynomial of exp(-R t); taylor:0 is none
  linear      w = 1 - R t, or C_avg + C_cue t with --linear C_AVG,C_CUE (Totsuka-Levoy)
--extinction alone means --cue exp. A .npy holds I(b) exactly, in the units of the volume;
with --normalise it holds the paper's p / (1 - beta_final) instead.

--precision q31|q15 renders through fvr-core's fixed-point pipeline (what an FPU-less
microcontroller runs): plain and exp cues, no --light, one thread; the image is converted to
float32 for the output. Q31 adds nothing measurable to f32's error; Q15 holds about 16 bits
(relative L2 errors of a few 1e-4) and halves the spectrum's memory.";

const BENCH_EXAMPLES: &str = "\
Examples:
  fvr bench --phantom blobs:128 --views 64 --tolerance 3e-4 --threads 2 --json
  fvr bench --phantom blobs:128 --sweep-tolerance 1e-2,1e-3,3e-4,1e-6 --svg curve.svg
  fvr bench --phantom blobs:128 --views 64 --sweep-width 3,4,5,6,7,8,9 --svg widths.svg
  fvr bench --phantom blobs:128 --views 64 --tolerance 1e-6 --widths fitted --threads 2
  fvr bench --phantom blobs:64 --sweep-backend core,simd --sweep-threads 1,2
  fvr bench --phantom blobs:64 --sweep-precision f32,q31,q15 --tolerance 1e-3
  fvr bench --phantom blobs:64 --precision q15 --cue exp --extinction 0.03 --json
  fvr bench --phantom blobs --sweep-n 32,64,128,256 --tolerance 3e-4
  fvr bench --phantom blobs:128 --cue exp --extinction 0.0156 --tolerance 1e-6
  fvr bench ct_head.nrrd --views 16 --tolerance 1e-3

Views: V_i = (r cos phi, r sin phi, z), z = 1 - (2i+1)/K, r = sqrt(1 - z^2), phi = i pi (3 -
sqrt 5) (the peer benchmark's), up hint (0,1,0), or (0,0,1) when |V_y| > 0.99; images N x N
(the largest dim; --size to change). ms_per_view is the median over the K views of slice +
inverse 2D FFT + crop (one render call each, after one untimed warm-up view); batch_ms_per_view
is the same views rendered as batches of 64 (each view whole on one thread), wall time per
view, the median of three passes. error is the relative L2 error of view 0's slice values at
random points (--reference-points, not on the Nyquist row or column) against a float64
brute-force DTFT of the exact model, which by Parseval estimates the image error; for the
phantom error_closed_form compares the image with the blobs' closed form (plain and exp cues).
The fixed-point precisions (q31, q15) plan with their roundoff floor (q15 cannot be asked for
less than about 7e-4) and run on the core backend; in a sweep, a tolerance a precision cannot
reach is skipped with a note.";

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
aligned with it. All frames share one tone map: --window, or the min and max over all frames.
Depth cues, shading and colour (--cue, --extinction, --light, --tf, --scene) work as in render;
colour frames need --out-dir or --apng (a GIF is grey).";

const DEMO_EXAMPLES: &str = "\
Examples:
  fvr demo
  fvr demo out/demo --pdb 1hpv.pdb --n 64

Writes, into DIR, the red sphere behind a blue plane seen along +z and -z with R N = 6 (the
front object hides the other, so the colours flip) and with R = 0 (mirror images), and a
molecule (CPK colours) with and without exponential depth cueing: each as the Fourier render
beside the spatial ray caster's image of the same view, as a PNG (Fourier left) and two .npy,
and an index.md listing every file with the measured relative L2 difference of the two.";

/// Where the volume comes from (shared by every subcommand).
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Input")]
// Not `required`: clap would print all three sources in every usage line. A missing input is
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
    /// A built-in colour scene: sphere-plane[:N] (the paper's red sphere behind a blue plane
    /// seen along +z, an N^3 volume, N defaults to 64) or molecule:FILE.pdb (Gaussian atoms in
    /// CPK colours: C grey, O red, N blue, S yellow, P orange, others pink)
    #[arg(long, value_name = "SCENE", value_parser = parse_scene)]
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
    /// The plan's kernel width: worst-case (the tolerance holds for any volume of these
    /// dimensions), or fitted to this volume's energy profile (fewer taps when its energy
    /// stays off the box faces; every view but an exponentially cued one, which has its own
    /// check, is then judged by its spectra's own data-aware estimate and refused if it misses)
    #[arg(long, value_enum, default_value_t = WidthsArg::WorstCase)]
    pub widths: WidthsArg,
    /// Kernel widths of exponentially cued views: worst-case (the same for every volume, so
    /// the tolerance holds whatever the data), or fitted per view to this volume's data-aware
    /// estimate (fewer taps when its energy stays off the box faces)
    #[arg(long, value_enum, default_value_t = WidthsArg::WorstCase)]
    pub cue_widths: WidthsArg,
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
    pub look: LookOpts,
    #[command(flatten)]
    pub planned: PlannedOpts,
}

/// Depth cue, shading and colour: resolved and checked by [`crate::look::resolve`] and
/// [`crate::colour`].
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Depth cue, shading and colour")]
pub struct LookOpts {
    /// Depth cue: none, exp, exp-paper, taylor:N (N = 0..8) or linear (see below) [default:
    /// exp with --extinction, else none]
    #[arg(long, value_name = "CUE", value_parser = parse_cue)]
    pub cue: Option<Cue>,
    /// Homogeneous extinction R >= 0 per voxel (per pixel width) of the exp, exp-paper, taylor
    /// and linear cues: w(t) = exp(-R t)
    #[arg(long, value_name = "R", value_parser = parse_extinction, allow_hyphen_values = true)]
    pub extinction: Option<f64>,
    /// The linear cue's weight C_avg + C_cue t instead of 1 - R t
    #[arg(long, value_name = "C_AVG,C_CUE", value_parser = parse_pair,
          allow_hyphen_values = true)]
    pub linear: Option<[f64; 2]>,
    /// Taps per axis of the paper's widened filter H' = B*H (--cue exp-paper), 1 to 16
    /// [default: 16]
    #[arg(long, value_name = "W")]
    pub paper_width: Option<usize>,
    /// Divide each pixel by its opacity 1 - exp(-R L) and measure depth from where the ray
    /// enters the box (the paper's p / (1 - beta_final)); needs R > 0
    #[arg(long, alias = "normalize")]
    pub normalise: bool,
    /// Transfer function (value red green blue opacity per line): renders the RGB emission
    /// colour x opacity, one spectrum per distinct channel; see the README for the format
    #[arg(long, value_name = "FILE")]
    pub tf: Option<PathBuf>,
    /// Totsuka-Levoy directional shading: the emission becomes ambient q + diffuse L.grad q,
    /// L the unit direction towards the light, in volume axes
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub light: Option<[f64; 3]>,
    /// Shading: weight of the unshaded emission [default: 0.4]
    #[arg(long, value_name = "A", requires = "light", value_parser = parse_finite,
          allow_hyphen_values = true)]
    pub ambient: Option<f64>,
    /// Shading: weight of the gradient term [default: 0.6]
    #[arg(long, value_name = "D", requires = "light", value_parser = parse_finite,
          allow_hyphen_values = true)]
    pub diffuse: Option<f64>,
}

/// Which implementation renders, on how many threads, in which arithmetic; checked by
/// [`PlannedOpts::check`]. fvr-simd renders in f32 only, so the fixed-point precisions run on
/// the core backend: chosen automatically when `--backend` is not given, refused when
/// `--backend simd` is.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Engine")]
pub struct PlannedOpts {
    /// Arithmetic of the renderer: f32 (floating point), or q31 / q15, fvr-core's fixed-point
    /// pipeline (integer only per sample, block floating point; Q15 halves the spectrum's
    /// memory). Fixed point renders --cue none and exp without --light, on the core backend
    #[arg(long, value_name = "f32|q31|q15", default_value = "f32", value_parser = parse_precision)]
    pub precision: Precision,
    /// Which implementation renders: simd (fvr-simd: SIMD and threads, f32 only) or core
    /// (fvr-core: the scalar reference and the fixed-point pipeline, one thread) [default: simd
    /// for f32, core for q31 and q15]
    #[arg(long, value_enum)]
    pub backend: Option<Backend>,
    /// Worker threads of the simd backend [default: the available cores]
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Slice points of unlit plain and exp views: fitted leaves out those whose bound, from the
    /// spectrum's radial envelope (one extra pass after prepare), fits in the share of the
    /// tolerance the kernel leaves free, checked against each image made (a view that misses
    /// is rendered whole); full renders every point; auto is fitted from 8 views on (bench,
    /// turntable), full for fewer (the pass costs about what a few views save)
    #[arg(long, value_enum, default_value_t = BandArg::Auto)]
    pub band: BandArg,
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
    /// Output: .npy = float32 (H, W), exactly I(b), or (H, W, 3) for colour; .png = grey or
    /// RGB, tone-mapped
    #[arg(short, long, value_name = "OUT", help_heading = "Output")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct InfoCmd {
    #[command(flatten)]
    pub input: InputArgs,
    /// The sample format whose memory is reported (f32, q31, q15); the other two are listed
    /// beside it
    #[arg(long, value_name = "f32|q31|q15", default_value = "f32", value_parser = parse_precision)]
    pub precision: Precision,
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
    /// Write an animated GIF (8-bit grey; not for colour)
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with = "apng",
        help_heading = "Output"
    )]
    pub gif: Option<PathBuf>,
    /// Write an animated PNG (8- or 16-bit, grey or RGB)
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub apng: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct DemoCmd {
    /// Folder for the images and index.md (created if missing; files of the same names are
    /// replaced)
    #[arg(value_name = "DIR", default_value = "demo")]
    pub dir: PathBuf,
    /// The molecule: a PDB file [default: the built-in 1HPV, HIV-1 protease with an inhibitor]
    #[arg(long, value_name = "FILE")]
    pub pdb: Option<PathBuf>,
    /// Voxel size in Å of the molecule's density grid
    #[arg(long, value_name = "A", default_value_t = 1.0)]
    pub pdb_resolution: f64,
    /// Side N of the sphere-plane scene's N^3 volume (8 to 256)
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub n: usize,
    /// Magnification of the PNGs (pixel replication) [default: each image at least 256 pixels
    /// wide]
    #[arg(long, value_name = "K")]
    pub zoom: Option<usize>,
    /// Target relative L2 error of the Fourier renders
    #[arg(
        long,
        value_name = "EPS",
        default_value_t = 1e-3,
        allow_hyphen_values = true
    )]
    pub tolerance: f64,
}

#[derive(Args, Debug)]
pub struct BenchCmd {
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub opts: RenderOpts,
    /// Views per configuration, spread evenly over the sphere (Fibonacci)
    #[arg(long, value_name = "K", default_value_t = 16, help_heading = "Bench")]
    pub views: usize,
    /// Sweep the tolerance over these values (instead of --tolerance)
    #[arg(
        long,
        value_name = "EPS,..",
        value_delimiter = ',',
        allow_hyphen_values = true,
        help_heading = "Bench"
    )]
    pub sweep_tolerance: Vec<f64>,
    /// Sweep the backend
    #[arg(
        long,
        value_name = "B,..",
        value_delimiter = ',',
        value_enum,
        help_heading = "Bench"
    )]
    pub sweep_backend: Vec<Backend>,
    /// Sweep the precision (f32, q31, q15): one run shows their speed and error side by side
    /// (the fixed-point precisions run on the core backend)
    #[arg(
        long,
        value_name = "P,..",
        value_delimiter = ',',
        value_parser = parse_precision,
        help_heading = "Bench"
    )]
    pub sweep_precision: Vec<Precision>,
    /// Sweep the thread count (simd backend)
    #[arg(
        long,
        value_name = "T,..",
        value_delimiter = ',',
        help_heading = "Bench"
    )]
    pub sweep_threads: Vec<usize>,
    /// Sweep the size N of the phantom (--phantom only); fits the growth exponent of the
    /// per-view time
    #[arg(
        long,
        value_name = "N,..",
        value_delimiter = ',',
        help_heading = "Bench"
    )]
    pub sweep_n: Vec<usize>,
    /// Sweep the kernel width (taps per axis, 2 to 16) instead of letting the tolerance pick
    /// it: each width's kernel family and shape are tuned and its weight tables fitted as
    /// closely as f32 holds them (a 1e-6 plan's fit), and its error is measured and reported
    /// whatever it reaches: the speed-against-error curve by width
    #[arg(
        long,
        value_name = "W,..",
        value_delimiter = ',',
        help_heading = "Bench"
    )]
    pub sweep_width: Vec<usize>,
    /// Write the speed-error curve (ms per view against error, one line per backend and
    /// thread count) as an SVG plot
    #[arg(long, value_name = "FILE", help_heading = "Bench")]
    pub svg: Option<PathBuf>,
    /// Slice points of view 0 checked against the brute-force DTFT [default: 4000, fewer
    /// above 128^3 voxels so the reference stays within seconds]
    #[arg(long, value_name = "P", help_heading = "Bench")]
    pub reference_points: Option<usize>,
    /// Prepares timed per configuration (the median is reported)
    #[arg(long, value_name = "R", default_value_t = 3, help_heading = "Bench")]
    pub prepare_reps: usize,
    /// Rounds of the view timings (every view once, then the batch passes), one after the
    /// other: ms_per_view and batch_ms_per_view are the medians over the rounds of each round's
    /// figure, each round's own in ms_per_view_rounds and batch_ms_per_view_rounds (on a shared
    /// machine one round in a few can be disturbed outright)
    #[arg(long, value_name = "R", default_value_t = 1, help_heading = "Bench")]
    pub rounds: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phantom {
    /// The demo blobs in an N^3 volume.
    Blobs(usize),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Scene {
    /// The paper's red sphere behind a blue plane in an N^3 volume.
    SpherePlane(usize),
    /// Gaussian atoms of a PDB file in CPK colours.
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
pub enum WidthsArg {
    WorstCase,
    Fitted,
}

impl WidthsArg {
    /// The option value, as reports print it.
    pub fn name(self) -> &'static str {
        match self {
            WidthsArg::WorstCase => "worst-case",
            WidthsArg::Fitted => "fitted",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BandArg {
    Auto,
    Fitted,
    Full,
}

/// Views from which `--band auto` records the envelope.
pub const AUTO_BAND_VIEWS: usize = 8;

impl BandArg {
    /// `auto` decided for a run of `views` views: fitted from [`AUTO_BAND_VIEWS`] on (a run's
    /// options with it decided: [`PlannedOpts::for_views`]).
    pub fn resolve(self, views: usize) -> BandArg {
        match self {
            BandArg::Auto if views >= AUTO_BAND_VIEWS => BandArg::Fitted,
            BandArg::Auto => BandArg::Full,
            b => b,
        }
    }

    /// The option value, as reports print it.
    pub fn name(self) -> &'static str {
        match self {
            BandArg::Auto => "auto",
            BandArg::Fitted => "fitted",
            BandArg::Full => "full",
        }
    }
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
    ExpPaper,
    Taylor(u32),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    Core,
    Simd,
}

impl PlannedOpts {
    /// These options for a run of `views` views, `--band auto` decided ([`BandArg::resolve`]).
    pub fn for_views(&self, views: usize) -> PlannedOpts {
        PlannedOpts {
            band: self.band.resolve(views),
            ..self.clone()
        }
    }

    /// Refuses contradictory engine options: a fixed-point precision with `--backend simd` (fvr-simd
    /// is f32 only) or with more than one thread (the core backend has one), threads for the
    /// core backend, zero threads.
    pub fn check(&self) -> Result<(), String> {
        let p = self.precision;
        if p.is_fixed() {
            if self.backend == Some(Backend::Simd) {
                return Err(format!(
                    "--backend simd: fvr-simd renders in f32 only; --precision {p} runs on the \
                     core backend (leave --backend out, or give --backend core)"
                ));
            }
            match self.threads {
                Some(0) => {}
                Some(t) if t > 1 => {
                    return Err(format!(
                        "--threads {t}: --precision {p} renders on one thread (the core \
                         backend); leave --threads out, or use --precision f32"
                    ))
                }
                _ => {}
            }
        }
        check_threads(self.backend(), self.threads)
    }

    /// The backend that renders: the one given, else core for the fixed-point precisions and
    /// simd for f32.
    pub fn backend(&self) -> Backend {
        self.backend.unwrap_or(default_backend(self.precision))
    }

    /// Where [`PlannedOpts::backend`] comes from, for the report.
    pub fn backend_from(&self) -> &'static str {
        match (self.backend, self.precision.is_fixed()) {
            (Some(_), _) => "--backend",
            (None, true) => "automatic: fvr-simd is f32 only",
            (None, false) => "default",
        }
    }

    /// fvr-core in f32 (the reference `fvr demo` renders with).
    pub fn core() -> PlannedOpts {
        PlannedOpts {
            precision: Precision::F32,
            backend: Some(Backend::Core),
            threads: None,
            band: BandArg::Auto,
        }
    }

    /// Threads the backend runs on: the simd backend's `--threads` (default: the available
    /// cores), 1 for the core backend.
    pub fn thread_count(&self) -> usize {
        thread_count(self.backend(), self.threads)
    }
}

/// The backend a precision renders on when `--backend` is not given.
pub fn default_backend(precision: Precision) -> Backend {
    if precision.is_fixed() {
        Backend::Core
    } else {
        Backend::Simd
    }
}

/// Checks a thread count for a backend.
pub fn check_threads(backend: Backend, threads: Option<usize>) -> Result<(), String> {
    match (backend, threads) {
        (_, Some(0)) => Err("--threads 0: give at least 1 thread".into()),
        (Backend::Core, Some(t)) if t > 1 => Err(format!(
            "--threads {t}: the core backend (fvr-core) renders on one thread; use --backend \
             simd"
        )),
        _ => Ok(()),
    }
}

/// Threads a backend runs on.
pub fn thread_count(backend: Backend, threads: Option<usize>) -> usize {
    match backend {
        Backend::Core => 1,
        Backend::Simd => {
            threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        }
    }
}

impl Backend {
    /// The name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Core => "core",
            Backend::Simd => "simd",
        }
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

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    numbers::<2>(s, "two numbers C_AVG,C_CUE")
}

fn parse_finite(s: &str) -> Result<f64, String> {
    let [v] = numbers::<1>(s, "a number")?;
    Ok(v)
}

/// An extinction: a finite number >= 0 (per voxel).
pub fn parse_extinction(s: &str) -> Result<f64, String> {
    let what = "the extinction R must be a finite number >= 0 per voxel";
    let r: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number; {what}"))?;
    if !r.is_finite() {
        return Err(format!("{s} is not finite; {what}"));
    }
    if r < 0.0 {
        return Err(format!("{s} is negative; {what}"));
    }
    Ok(r)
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

/// `f32`, `q31` or `q15` (any case), as fvr-core parses it.
pub fn parse_precision(s: &str) -> Result<Precision, String> {
    Precision::parse(s).ok_or_else(|| format!("{s:?}: expected f32, q31 or q15"))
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

/// Sides the sphere-plane scene may have.
pub const SCENE_SIDES: std::ops::RangeInclusive<usize> = 8..=512;

fn parse_scene(s: &str) -> Result<Scene, String> {
    if let Some(rest) = s.strip_prefix("sphere-plane") {
        let n = match rest.strip_prefix(':') {
            None if rest.is_empty() => 64,
            None => return Err("expected sphere-plane[:N] or molecule:FILE.pdb".into()),
            Some(n) => count(n, "sphere-plane:N with N from 8 to 512")?,
        };
        if !SCENE_SIDES.contains(&n) {
            return Err(format!("sphere-plane:{n}: N must be from 8 to 512"));
        }
        return Ok(Scene::SpherePlane(n));
    }
    match s.strip_prefix("molecule:") {
        Some(f) if !f.is_empty() => Ok(Scene::Molecule(PathBuf::from(f))),
        _ => Err("expected sphere-plane[:N] or molecule:FILE.pdb".into()),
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
        "exp-paper" => Ok(Cue::ExpPaper),
        _ => match s.strip_prefix("taylor:").map(str::parse::<u32>) {
            Some(Ok(n)) => Ok(Cue::Taylor(n)),
            _ => Err("expected none, exp, exp-paper, taylor:N or linear".into()),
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
        assert_eq!(parse_cue("exp-paper").unwrap(), Cue::ExpPaper);
        assert!(parse_cue("taylor:x").is_err());
        assert_eq!(
            parse_scene("molecule:a.pdb").unwrap(),
            Scene::Molecule("a.pdb".into())
        );
        assert_eq!(parse_scene("sphere-plane").unwrap(), Scene::SpherePlane(64));
        assert_eq!(
            parse_scene("sphere-plane:40").unwrap(),
            Scene::SpherePlane(40)
        );
        assert!(parse_scene("sphere-plane:4").is_err());
        assert!(parse_scene("sphere-planes").is_err());
        assert_eq!(parse_extinction("0.25").unwrap(), 0.25);
        assert_eq!(parse_extinction("0").unwrap(), 0.0);
        for bad in ["-1", "nan", "inf", "-inf", "x", ""] {
            assert!(parse_extinction(bad).is_err(), "{bad}");
        }
        assert_eq!(fmt_vec([0.0, -1.5, 2.0]), "0,-1.5,2");
        assert_eq!(parse_precision("Q15").unwrap(), Precision::Q15);
        assert_eq!(parse_precision("f32").unwrap(), Precision::F32);
        assert!(parse_precision("q7").is_err());
    }

    #[test]
    fn engine_rules() {
        let o = |p, b, t| PlannedOpts {
            precision: p,
            backend: b,
            threads: t,
            band: BandArg::Auto,
        };
        use Precision::*;
        assert_eq!(o(F32, None, None).backend(), Backend::Simd);
        assert_eq!(o(Q15, None, None).backend(), Backend::Core);
        assert_eq!(o(Q31, None, None).backend(), Backend::Core);
        assert_eq!(o(Q31, None, Some(4)).thread_count(), 1);
        assert!(o(Q15, None, None).check().is_ok());
        assert!(o(Q15, None, Some(1)).check().is_ok());
        assert!(o(Q15, Some(Backend::Core), None).check().is_ok());
        let e = o(Q15, Some(Backend::Simd), None).check().unwrap_err();
        assert!(
            e.contains("--backend simd") && e.contains("f32 only"),
            "{e}"
        );
        let e = o(Q31, None, Some(2)).check().unwrap_err();
        assert!(e.contains("--threads 2") && e.contains("q31"), "{e}");
        assert!(o(Q31, None, Some(0)).check().is_err());
        assert!(o(F32, Some(Backend::Core), Some(2)).check().is_err());
        assert!(o(F32, None, Some(2)).check().is_ok());
    }
}
