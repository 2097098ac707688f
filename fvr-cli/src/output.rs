//! Output files: which kind a path asks for, checks made before any work, tone mapping, and
//! the animated PNG and GIF writers.
//!
//! Every file goes through the write-then-rename helper of [`crate::io`], so a failure leaves
//! no partial file; the checks here run before the input is even loaded, so a bad output path
//! costs nothing.

use crate::failure::{buffer, Failure};
use crate::io::write_atomic;
use fvr_core::colour::{interleave, Channels};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Npy,
    Png,
}

/// The kind of image file `path` names, by extension.
pub fn kind(path: &Path) -> Result<Kind, Failure> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("npy") => Ok(Kind::Npy),
        Some("png") => Ok(Kind::Png),
        _ => Err(Failure::usage(format!(
            "--out {}: the output must end in .npy (the exact float32 image) or .png",
            path.display()
        ))),
    }
}

/// Checks that a file can be put at `path`: its folder exists, and it is not a folder itself.
pub fn check_file(flag: &str, path: &Path) -> Result<(), Failure> {
    let shown = path.display();
    if path.file_name().is_none() {
        return Err(Failure::usage(format!("{flag} {shown}: not a file name")));
    }
    if path.is_dir() {
        return Err(Failure::usage(format!("{flag} {shown}: is a folder")));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Failure::usage(format!(
            "{flag} {shown}: the folder {} does not exist",
            dir.display()
        )));
    }
    Ok(())
}

/// Checks a folder for frames: it exists as a folder, or its parent does (it will be created).
pub fn check_dir(flag: &str, dir: &Path) -> Result<(), Failure> {
    let shown = dir.display();
    if dir.exists() {
        if !dir.is_dir() {
            return Err(Failure::usage(format!(
                "{flag} {shown}: exists and is not a folder"
            )));
        }
        return Ok(());
    }
    let parent = match dir.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(Failure::usage(format!(
            "{flag} {shown}: the folder {} does not exist",
            parent.display()
        )));
    }
    Ok(())
}

/// Smallest and largest value.
pub fn min_max(data: &[f32]) -> (f32, f32) {
    data.iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

/// Checks a `--window LOW,HIGH`.
pub fn check_window(w: Option<[f64; 2]>) -> Result<(), Failure> {
    match w {
        Some([lo, hi]) if lo >= hi => Err(Failure::usage(format!(
            "--window {lo},{hi}: LOW must be below HIGH"
        ))),
        _ => Ok(()),
    }
}

/// The image as written: grey (one sample per pixel) or RGB interleaved (three, `(H, W, 3)`),
/// from one rendered image per spectrum (`n` pixels each). Returns the channels and samples.
pub fn compose<I: AsRef<[f32]>>(
    channels: Option<&Channels>,
    images: &[I],
    n: usize,
) -> Result<(usize, Vec<f32>), Failure> {
    match channels {
        None => Ok((1, images[0].as_ref()[..n].to_vec())),
        Some(ch) => {
            let mut rgb = buffer(3 * n, 0.0f32, "RGB image")?;
            let views: Vec<&[f32]> = images.iter().map(|i| &i.as_ref()[..n]).collect();
            interleave(ch, &views, &mut rgb).map_err(|e| Failure::core("colour", e))?;
            Ok((3, rgb))
        }
    }
}

/// Files a command has written, removed again (with the folder it created) unless
/// [`Written::keep`] is called: a command that fails part way leaves nothing behind.
#[derive(Default)]
pub struct Written {
    pub files: Vec<PathBuf>,
    pub created_dir: Option<PathBuf>,
    done: bool,
}

impl Written {
    /// The run completed: keep everything.
    pub fn keep(mut self) {
        self.done = true;
    }
}

impl Drop for Written {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        for f in &self.files {
            let _ = std::fs::remove_file(f);
        }
        if let Some(d) = &self.created_dir {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// Linear tone map of `data` onto [0, 1] (clamped later by the PNG writer): LOW..HIGH to
/// black..white. A flat window (an image with one value) maps everything to black.
pub fn tone_map(data: &[f32], window: [f64; 2]) -> Vec<f32> {
    let [lo, hi] = window;
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 {
        return vec![0.0; data.len()];
    }
    data.iter()
        .map(|&v| ((v as f64 - lo) / span) as f32)
        .collect()
}

/// Quantises a tone-mapped image like [`crate::io::write_png`] does.
fn quantise8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    (v * 255.0 + 0.5) as u8
}

fn quantise16(v: f32) -> [u8; 2] {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    ((v * 65535.0 + 0.5) as u16).to_be_bytes()
}

fn io_err(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// Writes tone-mapped frames, grey (`channels` 1) or interleaved RGB (3), as an animated PNG
/// that loops forever.
pub fn write_apng(
    path: &Path,
    width: usize,
    height: usize,
    channels: usize,
    bits: u8,
    fps: f64,
    frames: &[Vec<f32>],
) -> std::io::Result<()> {
    let (w, h) = (width as u32, height as u32);
    let (num, den) = frame_delay(fps);
    write_atomic(path, |out| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(if channels == 3 {
            png::ColorType::Rgb
        } else {
            png::ColorType::Grayscale
        });
        enc.set_depth(if bits == 16 {
            png::BitDepth::Sixteen
        } else {
            png::BitDepth::Eight
        });
        enc.set_animated(frames.len() as u32, 0).map_err(io_err)?;
        enc.set_frame_delay(num, den).map_err(io_err)?;
        let mut writer = enc.write_header().map_err(io_err)?;
        for f in frames {
            let bytes: Vec<u8> = if bits == 16 {
                f.iter().flat_map(|&v| quantise16(v)).collect()
            } else {
                f.iter().map(|&v| quantise8(v)).collect()
            };
            writer.write_image_data(&bytes).map_err(io_err)?;
        }
        writer.finish().map_err(io_err)?;
        Ok(())
    })
}

/// APNG frame delay as a fraction of a second.
fn frame_delay(fps: f64) -> (u16, u16) {
    let ms = (1000.0 / fps).round().clamp(1.0, 65535.0);
    (ms as u16, 1000)
}

/// Writes tone-mapped grey frames as a GIF (256 grey levels) that loops forever.
pub fn write_gif(
    path: &Path,
    width: usize,
    height: usize,
    fps: f64,
    frames: &[Vec<f32>],
) -> std::io::Result<()> {
    let (w, h) = (width as u16, height as u16);
    let palette: Vec<u8> = (0..=255u8).flat_map(|g| [g, g, g]).collect();
    // GIF delays are in hundredths of a second.
    let delay = (100.0 / fps).round().clamp(1.0, 65535.0) as u16;
    write_atomic(path, |out| {
        let mut enc = gif::Encoder::new(&mut *out, w, h, &palette).map_err(io_err)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(io_err)?;
        for f in frames {
            let px: Vec<u8> = f.iter().map(|&v| quantise8(v)).collect();
            let mut frame = gif::Frame::from_indexed_pixels(w, h, px, None);
            frame.delay = delay;
            enc.write_frame(&frame).map_err(io_err)?;
        }
        drop(enc);
        out.flush()
    })
}

/// The frame file names for `n` frames: `frame_000.png`, wider when `n` needs it.
pub fn frame_name(k: usize, n: usize) -> String {
    let digits = (n.saturating_sub(1)).to_string().len().max(3);
    format!("frame_{k:0digits$}.png")
}

/// Checks the size limits of GIF (16-bit sides) and of the output formats.
pub fn check_gif_size(width: usize, height: usize) -> Result<(), Failure> {
    if width > u16::MAX as usize || height > u16::MAX as usize {
        return Err(Failure::usage(format!(
            "--gif: {width}x{height} is larger than a GIF can hold (65535)"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_maps() {
        assert_eq!(frame_name(7, 36), "frame_007.png");
        assert_eq!(frame_name(7, 1001), "frame_0007.png");
        assert_eq!(frame_name(999, 1000), "frame_999.png");
        assert_eq!(
            tone_map(&[0.0, 5.0, 10.0], [0.0, 10.0]),
            vec![0.0, 0.5, 1.0]
        );
        assert_eq!(tone_map(&[3.0, 3.0], [3.0, 3.0]), vec![0.0, 0.0]);
        assert_eq!(kind(Path::new("a/B.PNG")).unwrap(), Kind::Png);
        assert!(kind(Path::new("a.tif")).is_err());
        assert!(check_window(Some([1.0, 1.0])).is_err());
        assert_eq!(frame_delay(15.0), (67, 1000));
    }
}
