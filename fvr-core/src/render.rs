//! One view, end to end: spectrum + [`Frame`] -> per-view kernels -> slice -> image.
//!
//! The frame's cue decides the per-axis kernels (see [`crate::cue`]): the plan's real table
//! for plain views, complex tables for the exponential cue, derivative jets for the linear and
//! Taylor cues. Only what the frame asks for is computed: a plain view does no cue work.

use crate::camera::{Camera, ImageSize, View};
use crate::cue::{DepthCue, Light};
use crate::error::{Buffer, Error};
use crate::image::{synthesize, workspace_len};
use crate::kernel::table::MAX_WIDTH;
use crate::kernel::view::ComplexTable;
use crate::slice::{extract, AxisKernel, JetAxis, JetWeight, Weight};
use crate::spectrum::Spectrum;
use num_complex::{Complex32, Complex64};

/// What one image is: where the camera looks, its size, the depth cue and the lighting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// View direction and up hint.
    pub view: View,
    /// Image size.
    pub size: ImageSize,
    /// Depth cue.
    pub cue: DepthCue,
    /// Totsuka-Levoy directional shading, if any.
    pub light: Option<Light>,
}

impl Frame {
    /// A plain (uncued, unshaded) frame.
    pub fn plain(view: View, size: ImageSize) -> Frame {
        Frame {
            view,
            size,
            cue: DepthCue::None,
            light: None,
        }
    }
}

/// What a render did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameReport {
    /// The camera (basis, slice grid).
    pub camera: Camera,
    /// Taps per axis used by the slice.
    pub kernel_width: usize,
    /// The estimated relative L2 error of this image.
    pub estimate: f64,
}

/// Renders `frame` into `image` (row-major, row 0 at the top), using `workspace` (at least
/// `plan.memory_for_view(view, size).workspace` elements).
pub fn render(
    spectrum: &Spectrum,
    frame: &Frame,
    image: &mut [f32],
    workspace: &mut [Complex32],
) -> Result<FrameReport, Error> {
    render_channels(&[spectrum], frame, &mut [image], workspace)
}

/// Renders the same frame of several spectra prepared with one plan (the channels of a colour
/// scene): the per-view kernels are built once and serve every channel.
pub fn render_channels(
    spectra: &[&Spectrum],
    frame: &Frame,
    images: &mut [&mut [f32]],
    workspace: &mut [Complex32],
) -> Result<FrameReport, Error> {
    let Some(first) = spectra.first() else {
        return Err(Error::SpectrumMismatch);
    };
    let plan = first.plan();
    if images.len() != spectra.len()
        || spectra.iter().any(|s| {
            s.plan().dims() != plan.dims()
                || s.plan().grid() != plan.grid()
                || s.plan().kernel() != plan.kernel()
        })
    {
        return Err(Error::SpectrumMismatch);
    }
    frame.cue.validate()?;
    let light = match frame.light {
        Some(l) => Some((l, l.unit()?)),
        None => None,
    };
    let camera = Camera::new(&frame.view, frame.size, plan.dims())?;
    let needed = workspace_len(camera.lu, camera.lv);
    if workspace.len() < needed {
        return Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            needed,
            got: workspace.len(),
        });
    }
    let size = frame.size;
    for image in images.iter() {
        if image.len() < size.width * size.height {
            return Err(Error::BufferSize {
                buffer: Buffer::Image,
                needed: size.width * size.height,
                got: image.len(),
            });
        }
    }
    let dir = camera.dir;
    let fit_target = (plan.tolerance() * 0.02).max(2e-8);
    let mut estimate = view_estimate(spectra, &DepthCue::None, dir, None);
    let mut kernel_width = plan.kernel().width;
    let mut job = Channels {
        spectra,
        images,
        camera: &camera,
        cue: &frame.cue,
        ambient: light.map_or(1.0, |(l, _)| l.ambient),
        workspace,
    };
    // Without extinction the exponential and Taylor weights are 1: that is a plain view, and
    // it costs exactly what one does.
    let cue = match frame.cue {
        DepthCue::Exponential { extinction } | DepthCue::Taylor { extinction, .. }
            if extinction == 0.0 =>
        {
            DepthCue::None
        }
        cue => cue,
    };
    match cue {
        DepthCue::None => {
            estimate = view_estimate(spectra, &cue, dir, None);
            let finish = shading(light, dir, 0.0);
            job.run(plan.axis_tables(), |v, k| finish(*v, k))?;
        }
        DepthCue::Exponential { extinction: r } => {
            let axes = [0, 1, 2].map(|d| plan.exponential_table(d, r * dir[d], fit_target));
            let axes = [axes[0]?, axes[1]?, axes[2]?];
            estimate = view_estimate(spectra, &cue, dir, Some(&axes));
            if r > plan.max_extinction() {
                // Beyond what the plan was chosen for: the view's own estimate decides.
                check(plan, estimate)?;
            }
            kernel_width = axes.iter().map(|a| a.width()).max().unwrap_or(kernel_width);
            let finish = shading(light, dir, r);
            job.run([&axes[0], &axes[1], &axes[2]], |v, k| finish(*v, k))?;
        }
        DepthCue::ExponentialConvolved {
            extinction: r,
            width,
        } => {
            let w = if width == 0 {
                (plan.kernel().width + 4).min(MAX_WIDTH)
            } else {
                width
            };
            kernel_width = w;
            let axes = [0, 1, 2].map(|d| {
                ComplexTable::convolved(
                    plan.table(),
                    r * dir[d],
                    plan.dims()[d],
                    plan.grid()[d],
                    w,
                    plan.table().degree(),
                    fit_target,
                )
            });
            let axes = [axes[0]?.0, axes[1]?.0, axes[2]?.0];
            let finish = shading(light, dir, r);
            job.run([&axes[0], &axes[1], &axes[2]], |v, k| finish(*v, k))?;
        }
        DepthCue::Linear { average, slope } => {
            // Jets in the depth variable: coefficient 1 is the transform of q t.
            let axes = jet_axes(plan, dir, 1.0, 2)?;
            let finish = shading_jet(light, dir, |c: &JetWeight| {
                (
                    c.c[0] * average as f32 + c.c[1] * slope as f32,
                    c.c[0] * slope as f32,
                )
            });
            job.run([&axes[0], &axes[1], &axes[2]], |v, k| finish(v, k))?;
        }
        DepthCue::Taylor {
            extinction: r,
            order,
        } => {
            // Jets scaled by -R: the Taylor polynomial is the sum of the coefficients, its
            // derivative (for shading) -R times the sum of all but the last.
            let axes = jet_axes(plan, dir, -r, order + 1)?;
            let finish = shading_jet(light, dir, |c: &JetWeight| {
                let mut sum = Complex32::new(0.0, 0.0);
                let mut lower = Complex32::new(0.0, 0.0);
                for m in 0..=order {
                    sum += c.c[m];
                    if m < order {
                        lower += c.c[m];
                    }
                }
                (sum, lower * (-r) as f32)
            });
            job.run([&axes[0], &axes[1], &axes[2]], |v, k| finish(v, k))?;
        }
    }
    Ok(FrameReport {
        camera,
        kernel_width,
        estimate,
    })
}

/// The channels of one frame, sliced and transformed with the same kernels.
struct Channels<'a, 'b, 'c> {
    spectra: &'a [&'a Spectrum<'a>],
    images: &'b mut [&'c mut [f32]],
    camera: &'a Camera,
    cue: &'a DepthCue,
    ambient: f64,
    workspace: &'b mut [Complex32],
}

impl Channels<'_, '_, '_> {
    fn run<A: AxisKernel>(
        &mut self,
        axes: [&A; 3],
        finish: impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
    ) -> Result<(), Error> {
        for (spectrum, image) in self.spectra.iter().zip(self.images.iter_mut()) {
            extract(spectrum, self.camera, axes, &finish, self.workspace)?;
            let background = (spectrum.background() as f64 * self.ambient) as f32;
            let dims = spectrum.plan().dims();
            synthesize(
                self.camera,
                dims,
                background,
                self.cue,
                self.workspace,
                image,
            )?;
            // A finite spectrum can still give pixels beyond f32: sums of samples near its
            // range, or weights of a best-effort view at an extinction far past the plan's.
            let w = self.camera.size.width;
            let n = w * self.camera.size.height;
            if let Some(i) = image[..n].iter().position(|v| !v.is_finite()) {
                return Err(Error::ImageOverflow {
                    row: i / w,
                    col: i % w,
                });
            }
        }
        Ok(())
    }
}

/// The data-aware estimate of a view, the worst over its channels' energy profiles.
fn view_estimate(
    spectra: &[&Spectrum],
    cue: &DepthCue,
    dir: [f64; 3],
    exponential: Option<&[ComplexTable; 3]>,
) -> f64 {
    spectra
        .iter()
        .map(|s| s.plan().frame_estimate(s.profile(), cue, dir, exponential))
        .fold(0.0, f64::max)
}

fn check(plan: &crate::plan::Plan, estimate: f64) -> Result<(), Error> {
    if estimate > plan.tolerance() && !plan.best_effort() {
        return Err(Error::ToleranceUnreachable {
            requested: plan.tolerance(),
            best: estimate,
        });
    }
    Ok(())
}

/// The jet axes of a view: the jet variable e stands for `scale * t`, `t = V.x`, so axis d
/// carries `exp(e scale V_d x_d)`.
fn jet_axes(
    plan: &crate::plan::Plan,
    dir: [f64; 3],
    scale: f64,
    len: usize,
) -> Result<[JetAxis; 3], Error> {
    let t = [0, 1, 2].map(|d| plan.jet_tables(d, scale * dir[d], len));
    Ok([
        JetAxis::new(t[0]?, len),
        JetAxis::new(t[1]?, len),
        JetAxis::new(t[2]?, len),
    ])
}

/// The per-point multiplier of plain and exponential views: 1, or with shading
/// `ambient + diffuse 2 pi i z.L` at `z = k - i R V / 2 pi`.
fn shading(
    light: Option<(Light, [f64; 3])>,
    dir: [f64; 3],
    r: f64,
) -> impl Fn(Complex32, [f64; 3]) -> Complex32 {
    move |v, k| match light {
        None => v,
        Some((l, unit)) => {
            let kl = k[0] * unit[0] + k[1] * unit[1] + k[2] * unit[2];
            let vl = dir[0] * unit[0] + dir[1] * unit[1] + dir[2] * unit[2];
            // 2 pi i (k - i R V / 2 pi).L = 2 pi i k.L + R V.L
            let m = Complex64::new(
                l.ambient + l.diffuse * r * vl,
                l.diffuse * 2.0 * core::f64::consts::PI * kl,
            );
            v * Complex32::new(m.re as f32, m.im as f32)
        }
    }
}

/// The per-point value of jet cues: `combine` returns (transform of q w, transform of q w');
/// shading adds `diffuse (2 pi i k.L F[q w] - V.L F[q w'])` (integration by parts of
/// `L.grad q w(t)`).
fn shading_jet(
    light: Option<(Light, [f64; 3])>,
    dir: [f64; 3],
    combine: impl Fn(&JetWeight) -> (Complex32, Complex32),
) -> impl Fn(&JetWeight, [f64; 3]) -> Complex32 {
    move |c, k| {
        let (f, fd) = combine(c);
        match light {
            None => f,
            Some((l, unit)) => {
                let kl = k[0] * unit[0] + k[1] * unit[1] + k[2] * unit[2];
                let vl = dir[0] * unit[0] + dir[1] * unit[1] + dir[2] * unit[2];
                let grad = Complex32::new(0.0, (2.0 * core::f64::consts::PI * kl) as f32);
                f * l.ambient as f32 + (f * grad - fd * vl as f32) * l.diffuse as f32
            }
        }
    }
}

/// A plain render of `view` at `size` (no cue, no light).
pub fn render_plain(
    spectrum: &Spectrum,
    view: &View,
    size: ImageSize,
    image: &mut [f32],
    workspace: &mut [Complex32],
) -> Result<Camera, Error> {
    render(spectrum, &Frame::plain(*view, size), image, workspace).map(|r| r.camera)
}
