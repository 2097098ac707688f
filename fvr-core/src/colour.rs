//! Colour by material classification: a transfer function from scalar values to RGB emission.
//!
//! In: scalar samples and a piecewise-linear [`TransferFunction`] (control points of value,
//! colour and opacity). Out: per-channel emission volumes `p_c(x) = c(v(x)) alpha(v(x))`, the
//! paper's premultiplied colour `p = c alpha` (section 2.1), each rendered from its own spectrum.
//! The homogeneous depth cue stands in for the opacity's occlusion (eq. 8): FVR composites with
//! one extinction R for the whole scene, so alpha here only scales emission.
//!
//! Only as many spectra as the scene needs are prepared: [`Channels`] maps R, G and B to
//! distinct emission volumes, so a grey scene costs one spectrum, equal channels share one and a
//! channel that is black everywhere costs none.

use crate::error::{Buffer, Error};

/// Most control points a transfer function holds.
pub const MAX_POINTS: usize = 64;

/// One control point: at `value`, colour `colour` (linear RGB) and opacity `opacity`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlPoint {
    /// The scalar value.
    pub value: f32,
    /// Linear RGB in [0, inf).
    pub colour: [f32; 3],
    /// Opacity (emission density scale) in [0, inf).
    pub opacity: f32,
}

/// A piecewise-linear transfer function; constant beyond its first and last points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferFunction {
    points: [ControlPoint; MAX_POINTS],
    len: usize,
}

/// Which spectrum each of R, G, B is rendered from (`None`: black, nothing to render).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channels {
    /// Distinct emission volumes.
    pub spectra: usize,
    /// For R, G, B: the index of its emission volume.
    pub index: [Option<usize>; 3],
    /// For each emission volume: the colour channel whose emission it holds.
    pub source: [usize; 3],
}

impl TransferFunction {
    /// A transfer function from control points sorted by strictly increasing value, each with
    /// finite, non-negative colour and opacity, and no emission `colour * opacity` (largest
    /// colour times largest opacity) beyond half of f32's range.
    pub fn new(points: &[ControlPoint]) -> Result<TransferFunction, Error> {
        if points.is_empty() || points.len() > MAX_POINTS {
            return Err(Error::InvalidTransferFunction);
        }
        for (i, p) in points.iter().enumerate() {
            let ok = p.value.is_finite()
                && p.opacity.is_finite()
                && p.opacity >= 0.0
                && p.colour.iter().all(|c| c.is_finite() && *c >= 0.0)
                && (i == 0 || points[i - 1].value < p.value);
            if !ok {
                return Err(Error::InvalidTransferFunction);
            }
        }
        if !emission_fits(points) {
            return Err(Error::InvalidTransferFunction);
        }
        let blank = ControlPoint {
            value: 0.0,
            colour: [0.0; 3],
            opacity: 0.0,
        };
        let mut all = [blank; MAX_POINTS];
        all[..points.len()].copy_from_slice(points);
        Ok(TransferFunction {
            points: all,
            len: points.len(),
        })
    }

    /// The control points.
    pub fn points(&self) -> &[ControlPoint] {
        &self.points[..self.len]
    }

    /// Colour and opacity at `v` (linear interpolation between points).
    pub fn lookup(&self, v: f32) -> ([f32; 3], f32) {
        let pts = self.points();
        let first = pts[0];
        let last = pts[pts.len() - 1];
        if v.is_nan() || v <= first.value {
            return (first.colour, first.opacity);
        }
        if v >= last.value {
            return (last.colour, last.opacity);
        }
        let i = pts.partition_point(|p| p.value <= v);
        let (a, b) = (pts[i - 1], pts[i]);
        // In f64: the differences of f32 values far apart (-3e38 and 3e38) overflow f32, and
        // inf / inf would make t NaN. The mix stays between its ends, so the casts are finite.
        let t = (v as f64 - a.value as f64) / (b.value as f64 - a.value as f64);
        let mix = |x: f32, y: f32| (x as f64 + (y as f64 - x as f64) * t) as f32;
        (
            [
                mix(a.colour[0], b.colour[0]),
                mix(a.colour[1], b.colour[1]),
                mix(a.colour[2], b.colour[2]),
            ],
            mix(a.opacity, b.opacity),
        )
    }

    /// Premultiplied emission `c(v) alpha(v)` of channel `c` (0 = R, 1 = G, 2 = B).
    pub fn emission(&self, v: f32, c: usize) -> f32 {
        let (colour, alpha) = self.lookup(v);
        colour[c.min(2)] * alpha
    }

    /// The distinct emission volumes R, G and B need. Two channels share a volume when their
    /// colours agree at every control point (then they agree everywhere); a channel whose
    /// emission is zero at every point (colour or opacity 0) needs none.
    pub fn channels(&self) -> Channels {
        let pts = self.points();
        let mut out = Channels {
            spectra: 0,
            index: [None; 3],
            source: [0; 3],
        };
        for c in 0..3 {
            if pts.iter().all(|p| p.colour[c] * p.opacity == 0.0) {
                continue;
            }
            let same = (0..c).find(|&e| {
                out.index[e].is_some() && pts.iter().all(|p| p.colour[e] == p.colour[c])
            });
            out.index[c] = match same {
                Some(e) => out.index[e],
                None => {
                    out.source[out.spectra] = c;
                    out.spectra += 1;
                    Some(out.spectra - 1)
                }
            };
        }
        out
    }

    /// Writes the emission of channel `c` for every sample of `volume` into `out`.
    pub fn classify(&self, volume: &[f32], c: usize, out: &mut [f32]) -> Result<(), Error> {
        if out.len() != volume.len() {
            return Err(Error::BufferSize {
                buffer: Buffer::Volume,
                needed: volume.len(),
                got: out.len(),
            });
        }
        if let Some(index) = volume.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteSample { index });
        }
        for (o, &v) in out.iter_mut().zip(volume) {
            *o = self.emission(v, c);
        }
        Ok(())
    }
}

/// Whether every emission `colour * opacity` the points can interpolate to fits in f32: the
/// largest colour times the largest opacity, with a factor 2 of headroom for the rounding of
/// the interpolation.
fn emission_fits(points: &[ControlPoint]) -> bool {
    let max = |f: &dyn Fn(&ControlPoint) -> f32| points.iter().map(f).fold(0.0f32, f32::max);
    let colour = max(&|p| p.colour[0].max(p.colour[1]).max(p.colour[2]));
    let opacity = max(&|p| p.opacity);
    colour as f64 * opacity as f64 <= f32::MAX as f64 * 0.5
}

/// Why a transfer-function text did not parse: the 1-based line and what was wrong there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// The line (1-based; 0 for the file as a whole).
    pub line: usize,
    /// What is wrong.
    pub problem: ParseProblem,
}

/// The kinds of [`ParseError`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParseProblem {
    /// A line does not hold exactly five numbers.
    FieldCount,
    /// A field is not a finite number.
    NotANumber,
    /// A colour or opacity is negative.
    Negative,
    /// Values are not strictly increasing.
    Unsorted,
    /// More than [`MAX_POINTS`] points.
    TooMany,
    /// No points at all.
    Empty,
    /// Some colour times some opacity overflows f32: the emission would be infinite.
    Overflow,
}

impl core::fmt::Display for ParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let what = match self.problem {
            ParseProblem::FieldCount => "expected 5 numbers: value red green blue opacity",
            ParseProblem::NotANumber => "a field is not a finite number",
            ParseProblem::Negative => "colour and opacity must be >= 0",
            ParseProblem::Unsorted => "values must increase strictly from line to line",
            ParseProblem::TooMany => "more than 64 control points",
            ParseProblem::Empty => "no control points",
            ParseProblem::Overflow => "colour times opacity overflows f32",
        };
        if self.line == 0 {
            write!(f, "transfer function: {what}")
        } else {
            write!(f, "transfer function line {}: {what}", self.line)
        }
    }
}

impl TransferFunction {
    /// Parses the text format:
    ///
    /// ```text
    /// # value   red   green  blue   opacity      ('#' starts a comment)
    /// -1000     0     0      0      0
    /// 300       1.0   0.85   0.7    0.02         (fields split by spaces, tabs or commas)
    /// ```
    ///
    /// One control point per line, values strictly increasing, colour and opacity >= 0, at most
    /// [`MAX_POINTS`] points; blank lines and comments are ignored.
    pub fn parse(text: &str) -> Result<TransferFunction, ParseError> {
        let blank = ControlPoint {
            value: 0.0,
            colour: [0.0; 3],
            opacity: 0.0,
        };
        let mut points = [blank; MAX_POINTS];
        let mut len = 0;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let content = raw.split('#').next().unwrap_or("");
            let mut fields = [0.0f32; 5];
            let mut count = 0;
            for field in content
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|f| !f.is_empty())
            {
                if count == 5 {
                    return Err(ParseError {
                        line,
                        problem: ParseProblem::FieldCount,
                    });
                }
                let v: f32 = field.parse().map_err(|_| ParseError {
                    line,
                    problem: ParseProblem::NotANumber,
                })?;
                if !v.is_finite() {
                    return Err(ParseError {
                        line,
                        problem: ParseProblem::NotANumber,
                    });
                }
                fields[count] = v;
                count += 1;
            }
            if count == 0 {
                continue;
            }
            if count != 5 {
                return Err(ParseError {
                    line,
                    problem: ParseProblem::FieldCount,
                });
            }
            if fields[1..].iter().any(|v| *v < 0.0) {
                return Err(ParseError {
                    line,
                    problem: ParseProblem::Negative,
                });
            }
            if len > 0 && points[len - 1].value >= fields[0] {
                return Err(ParseError {
                    line,
                    problem: ParseProblem::Unsorted,
                });
            }
            if len == MAX_POINTS {
                return Err(ParseError {
                    line,
                    problem: ParseProblem::TooMany,
                });
            }
            points[len] = ControlPoint {
                value: fields[0],
                colour: [fields[1], fields[2], fields[3]],
                opacity: fields[4],
            };
            len += 1;
        }
        if len == 0 {
            return Err(ParseError {
                line: 0,
                problem: ParseProblem::Empty,
            });
        }
        // Each line was checked above; what is left for `new` is the emission bound.
        TransferFunction::new(&points[..len]).map_err(|_| ParseError {
            line: 0,
            problem: ParseProblem::Overflow,
        })
    }
}

/// Interleaves up to three channel images (row-major W x H) into an RGB image (H, W, 3),
/// writing 0 for black channels.
pub fn interleave(channels: &Channels, images: &[&[f32]], rgb: &mut [f32]) -> Result<(), Error> {
    let n = images.first().map_or(0, |i| i.len());
    if images.len() < channels.spectra || images.iter().any(|i| i.len() != n) {
        return Err(Error::SpectrumMismatch);
    }
    if rgb.len() < 3 * n {
        return Err(Error::BufferSize {
            buffer: Buffer::Image,
            needed: 3 * n,
            got: rgb.len(),
        });
    }
    for (c, index) in channels.index.iter().enumerate() {
        for p in 0..n {
            rgb[3 * p + c] = index.map_or(0.0, |i| images[i][p]);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn point(value: f32, colour: [f32; 3], opacity: f32) -> ControlPoint {
        ControlPoint {
            value,
            colour,
            opacity,
        }
    }

    #[test]
    fn interpolates_and_premultiplies() {
        let tf = TransferFunction::new(&[
            point(0.0, [0.0, 0.0, 0.0], 0.0),
            point(2.0, [1.0, 0.5, 0.0], 0.8),
        ])
        .unwrap();
        let (c, a) = tf.lookup(1.0);
        assert_eq!((c, a), ([0.5, 0.25, 0.0], 0.4));
        assert_eq!(tf.emission(1.0, 0), 0.2);
        assert_eq!(tf.emission(5.0, 1), 0.4);
        assert_eq!(tf.emission(-5.0, 0), 0.0);
    }

    #[test]
    fn grey_scenes_cost_one_spectrum() {
        let grey =
            TransferFunction::new(&[point(0.0, [0.2; 3], 0.0), point(1.0, [0.9; 3], 1.0)]).unwrap();
        let ch = grey.channels();
        assert_eq!(ch.spectra, 1);
        assert_eq!(ch.index, [Some(0), Some(0), Some(0)]);
        // Red and blue only: two spectra, green black.
        let rb = TransferFunction::new(&[
            point(0.0, [1.0, 0.0, 0.0], 1.0),
            point(1.0, [0.0, 0.0, 1.0], 1.0),
        ])
        .unwrap();
        let ch = rb.channels();
        assert_eq!(ch.spectra, 2);
        assert_eq!(ch.index, [Some(0), None, Some(1)]);
        assert_eq!(&ch.source[..2], &[0, 2]);
        // Red equals green: shared.
        let y = TransferFunction::new(&[
            point(0.0, [1.0, 1.0, 0.1], 1.0),
            point(1.0, [0.3, 0.3, 0.0], 1.0),
        ])
        .unwrap();
        assert_eq!(y.channels().index, [Some(0), Some(0), Some(1)]);
    }

    #[test]
    fn parses_the_text_format() {
        let tf = TransferFunction::parse(
            "# CT bone\n-1000 0 0 0 0\n\n300, 1.0, 0.85, 0.7, 0.02  # soft\n1500\t1 1 1 0.5\n",
        )
        .unwrap();
        assert_eq!(tf.points().len(), 3);
        assert_eq!(tf.points()[1].colour, [1.0, 0.85, 0.7]);
        let err = |t: &str| TransferFunction::parse(t).unwrap_err();
        assert_eq!(err("1 2 3 4").problem, ParseProblem::FieldCount);
        assert_eq!(err("1 2 3 4 5 6").problem, ParseProblem::FieldCount);
        assert_eq!(err("0 0 0 0 0\n1 0 x 0 0").line, 2);
        assert_eq!(err("1 0 0 0 0\n1 0 0 0 0").problem, ParseProblem::Unsorted);
        assert_eq!(err("1 0 -1 0 0").problem, ParseProblem::Negative);
        assert_eq!(err("1 0 inf 0 0").problem, ParseProblem::NotANumber);
        assert_eq!(err("# nothing\n").problem, ParseProblem::Empty);
        let many: std::string::String = (0..65).map(|i| std::format!("{i} 1 1 1 1\n")).collect();
        assert_eq!(err(&many).problem, ParseProblem::TooMany);
    }

    #[test]
    fn bad_functions_are_errors() {
        assert!(TransferFunction::new(&[]).is_err());
        assert!(
            TransferFunction::new(&[point(1.0, [1.0; 3], 1.0), point(1.0, [1.0; 3], 1.0)]).is_err()
        );
        assert!(TransferFunction::new(&[point(0.0, [-1.0, 0.0, 0.0], 1.0)]).is_err());
        assert!(TransferFunction::new(&[point(f32::NAN, [1.0; 3], 1.0)]).is_err());
        // Colour times opacity overflowing f32 (found by fuzzing the text format).
        assert!(TransferFunction::new(&[point(-1.0, [2e38, 1.0, 1.0], 2000.0)]).is_err());
        assert!(TransferFunction::new(&[
            point(0.0, [3e38, 0.0, 0.0], 0.0),
            point(1.0, [0.0; 3], 3e38)
        ])
        .is_err());
        assert_eq!(
            TransferFunction::parse("-1 2e38 1 1 2000").unwrap_err(),
            ParseError {
                line: 0,
                problem: ParseProblem::Overflow
            }
        );
    }

    #[test]
    fn far_apart_values_interpolate_finitely() {
        // (v - a) and (b - a) overflow f32 here: t must not become inf / inf = NaN.
        let tf = TransferFunction::new(&[
            point(-3e38, [0.0; 3], 0.0),
            point(3e38, [1.0, 0.5, 0.25], 1.0),
        ])
        .unwrap();
        for v in [-2e38, 0.0, 1.5e38, 2.9e38] {
            let (c, a) = tf.lookup(v);
            assert!(
                a.is_finite() && c.iter().all(|x| x.is_finite()),
                "{v}: {c:?} {a}"
            );
        }
        let (c, a) = tf.lookup(1.5e38);
        assert!(
            (a - 0.75).abs() < 1e-6 && (c[0] - 0.75).abs() < 1e-6,
            "{c:?} {a}"
        );
    }
}
