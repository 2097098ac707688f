//! Colour: what the emission volumes of an image are, and how many spectra they cost.
//!
//! An image is rendered from one emission volume per distinct colour channel (fvr-core's
//! [`Channels`]): a grey image from the volume itself, a `--tf` image from the volume
//! classified by the transfer function (one spectrum per distinct channel, so a TF whose
//! channels are all equal costs one), the sphere-plane scene from its two (red sphere, blue
//! plane), a molecule from its CPK-coloured atoms (up to three).

use crate::failure::{buffer, Failure};
use crate::io::pdb::Atom;
use fvr_core::colour::{Channels, TransferFunction};
use fvr_core::scene::{SpherePlane, SPHERE_PLANE_CHANNELS};
use std::path::Path;

/// The emission volumes of an image.
pub struct Emission {
    /// `None` for a grey image (one volume); the RGB channels otherwise.
    pub channels: Option<Channels>,
    /// One volume per spectrum to prepare, x fastest.
    pub volumes: Vec<Vec<f32>>,
    /// Where the colours come from, for the report.
    pub from: String,
}

impl Emission {
    /// A grey image of `data`.
    pub fn grey(data: Vec<f32>) -> Emission {
        Emission {
            channels: None,
            volumes: vec![data],
            from: "grey (no transfer function)".into(),
        }
    }

    /// Smallest and largest emission over every volume.
    pub fn range(&self) -> (f32, f32) {
        self.volumes
            .iter()
            .flatten()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }
}

/// Reads and parses a transfer function file (one line of error naming the file and line).
pub fn load_tf(path: &Path) -> Result<TransferFunction, Failure> {
    let shown = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::usage(format!("--tf {shown}: cannot read: {e}")))?;
    TransferFunction::parse(&text).map_err(|e| Failure::usage(format!("--tf {shown}: {e}")))
}

/// The volume classified by the transfer function: one emission volume per distinct channel.
pub fn classify(tf: &TransferFunction, data: &[f32], shown: &str) -> Result<Emission, Failure> {
    let channels = tf.channels();
    if channels.spectra == 0 {
        return Err(Failure::usage(format!(
            "--tf {shown}: every control point has zero emission (colour x opacity), so the \
             image would be black"
        )));
    }
    let mut volumes = Vec::with_capacity(channels.spectra);
    for &source in &channels.source[..channels.spectra] {
        let mut out = buffer(data.len(), 0.0f32, "emission volume")?;
        tf.classify(data, source, &mut out)
            .map_err(|e| Failure::core("--tf", e))?;
        volumes.push(out);
    }
    Ok(Emission {
        channels: Some(channels),
        volumes,
        from: format!("--tf {shown}"),
    })
}

/// The paper's sphere-plane scene in an n^3 volume: red sphere, blue plane.
pub fn sphere_plane(n: usize) -> Result<Emission, Failure> {
    let scene = SpherePlane::new(n);
    let ch = SPHERE_PLANE_CHANNELS;
    let mut volumes = Vec::with_capacity(ch.spectra);
    for &c in &ch.source[..ch.spectra] {
        let mut v = buffer(n * n * n, 0.0f32, "scene")?;
        scene
            .sample(n, c, &mut v)
            .map_err(|e| Failure::core("scene", e))?;
        volumes.push(v);
    }
    Ok(Emission {
        channels: Some(ch),
        volumes,
        from: "sphere-plane scene (red sphere behind a blue plane seen along +z)".into(),
    })
}

/// CPK colours (linear RGB): C grey, O red, N blue, S yellow, P orange, others pink.
pub fn cpk(element: u32) -> [f64; 3] {
    match element {
        6 => [0.5, 0.5, 0.5],
        8 => [1.0, 0.05, 0.05],
        7 => [0.15, 0.25, 1.0],
        16 => [1.0, 0.85, 0.1],
        15 => [1.0, 0.5, 0.0],
        _ => [1.0, 0.45, 0.7],
    }
}

/// A molecule's emission: each atom's Gaussian (its electrons, Z x occupancy, as in the grey
/// PDB density) times its CPK colour, one grid per channel.
pub fn cpk_weight(a: &Atom) -> [f64; 3] {
    let c = cpk(a.element);
    let e = a.element as f64 * a.occupancy;
    [c[0] * e, c[1] * e, c[2] * e]
}

/// Channels for three R, G, B volumes: equal volumes share a spectrum, black ones get none.
pub fn dedup_rgb(rgb: [Vec<f32>; 3], from: String) -> Result<Emission, Failure> {
    let mut channels = Channels {
        spectra: 0,
        index: [None; 3],
        source: [0; 3],
    };
    let mut volumes: Vec<Vec<f32>> = Vec::new();
    for (c, v) in rgb.into_iter().enumerate() {
        if v.iter().all(|&x| x == 0.0) {
            continue;
        }
        match volumes.iter().position(|u| *u == v) {
            Some(i) => channels.index[c] = Some(i),
            None => {
                channels.index[c] = Some(volumes.len());
                channels.source[volumes.len()] = c;
                volumes.push(v);
            }
        }
    }
    channels.spectra = volumes.len();
    if volumes.is_empty() {
        return Err(Failure::usage(format!("{from}: the scene is empty")));
    }
    Ok(Emission {
        channels: Some(channels),
        volumes,
        from,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn example_transfer_functions_parse() {
        for (name, text) in [
            ("ct_bone.tf", include_str!("../examples/ct_bone.tf")),
            ("ct_grey.tf", include_str!("../examples/ct_grey.tf")),
            ("blobs.tf", include_str!("../examples/blobs.tf")),
        ] {
            let tf = TransferFunction::parse(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(tf.points().len() >= 2, "{name}");
        }
        let grey = TransferFunction::parse(include_str!("../examples/ct_grey.tf")).unwrap();
        assert_eq!(grey.channels().spectra, 1);
        let bone = TransferFunction::parse(include_str!("../examples/ct_bone.tf")).unwrap();
        assert_eq!(bone.channels().spectra, 3);
    }

    #[test]
    fn equal_channels_share_and_black_ones_cost_nothing() {
        let a = vec![1.0f32, 2.0];
        let e = dedup_rgb([a.clone(), vec![0.0; 2], a.clone()], "x".into()).unwrap();
        assert_eq!(e.channels.unwrap().index, [Some(0), None, Some(0)]);
        assert_eq!(e.volumes.len(), 1);
        let e = dedup_rgb([a.clone(), vec![3.0, 1.0], a], "x".into()).unwrap();
        let ch = e.channels.unwrap();
        assert_eq!(
            (ch.spectra, ch.index, ch.source[1]),
            (2, [Some(0), Some(1), Some(0)], 1)
        );
        assert!(dedup_rgb([vec![0.0], vec![0.0], vec![0.0]], "x".into()).is_err());
        assert_eq!(cpk(6), [0.5; 3]);
    }
}
