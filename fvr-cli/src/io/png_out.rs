//! PNG writer for rendered images.
//!
//! In: `width × height × channels` samples (1 = grey, 3 = RGB, interleaved), already tone-mapped
//! to [0, 1], row 0 at the top. Out: an 8- or 16-bit PNG (ISO/IEC 15948), written through the
//! shared write-then-rename helper. Values outside [0, 1] are clamped and NaN becomes 0, so a
//! stray sample cannot wrap around to a bright pixel.

use super::atomic;
use std::io;
use std::path::Path;

pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    channels: usize,
    bits: u8,
    data: &[f32],
) -> io::Result<()> {
    let invalid = |m: String| io::Error::new(io::ErrorKind::InvalidInput, m);
    let color = match channels {
        1 => png::ColorType::Grayscale,
        3 => png::ColorType::Rgb,
        c => return Err(invalid(format!("PNG channels must be 1 or 3, not {c}"))),
    };
    let depth = match bits {
        8 => png::BitDepth::Eight,
        16 => png::BitDepth::Sixteen,
        b => return Err(invalid(format!("PNG bit depth must be 8 or 16, not {b}"))),
    };
    let (w, h) = match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => (w, h),
        _ => return Err(invalid(format!("PNG size {width}x{height} is not allowed"))),
    };
    let expected = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(channels));
    if expected != Some(data.len()) {
        return Err(invalid(format!(
            "a {width}x{height}x{channels} image needs {} samples but {} were given",
            expected.map_or("too many".into(), |n| n.to_string()),
            data.len()
        )));
    }
    let max = if bits == 8 { 255.0 } else { 65535.0 };
    let quantise = |v: f32| {
        let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
        (v * max + 0.5) as u16
    };
    let bytes: Vec<u8> = if bits == 8 {
        data.iter().map(|&v| quantise(v) as u8).collect()
    } else {
        // PNG stores 16-bit samples big-endian.
        data.iter()
            .flat_map(|&v| quantise(v).to_be_bytes())
            .collect()
    };
    atomic::write_atomic(path, |out| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(color);
        enc.set_depth(depth);
        let mut writer = enc.write_header()?;
        writer.write_image_data(&bytes)?;
        writer.finish()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_util::scratch;
    use super::*;

    #[test]
    fn writes_decodable_png_and_refuses_bad_arguments() {
        let dir = scratch("png");
        let p = dir.join("img.png");
        let data = [0.0, 0.5, 1.0, 2.0, -1.0, f32::NAN];
        write_png(&p, 3, 2, 1, 16, &data).unwrap();
        let dec = png::Decoder::new(io::BufReader::new(std::fs::File::open(&p).unwrap()));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (3, 2));
        assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
        let px: Vec<u16> = buf
            .chunks_exact(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect();
        assert_eq!(px, vec![0, 32768, 65535, 65535, 0, 0]);
        write_png(&p, 2, 1, 3, 8, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]).unwrap();
        for (w, h, c, b, n) in [
            (3, 2, 2, 8, 12),
            (3, 2, 1, 12, 6),
            (0, 2, 1, 8, 0),
            (3, 2, 1, 8, 5),
        ] {
            assert!(write_png(&p, w, h, c, b, &vec![0.0; n]).is_err());
        }
        // The failed calls did not disturb the last good file.
        assert!(
            png::Decoder::new(io::BufReader::new(std::fs::File::open(&p).unwrap()))
                .read_info()
                .is_ok()
        );
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
