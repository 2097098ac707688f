//! One view, end to end: spectrum + view -> slice -> image.

use crate::camera::{Camera, ImageSize, View};
use crate::error::{Buffer, Error};
use crate::image::{synthesize, workspace_len};
use crate::slice::extract;
use crate::spectrum::Spectrum;
use num_complex::Complex32;

/// Renders `view` at `size` into `image` (row-major, row 0 at the top), using `workspace`
/// (at least `plan.memory_for_view(view, size).workspace` elements). Returns the camera used,
/// which tells the slice grid Lu x Lv.
pub fn render(
    spectrum: &Spectrum,
    view: &View,
    size: ImageSize,
    image: &mut [f32],
    workspace: &mut [Complex32],
) -> Result<Camera, Error> {
    let camera = Camera::new(view, size, spectrum.plan().dims())?;
    let needed = workspace_len(camera.lu, camera.lv);
    if workspace.len() < needed {
        return Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            needed,
            got: workspace.len(),
        });
    }
    if image.len() < size.width * size.height {
        return Err(Error::BufferSize {
            buffer: Buffer::Image,
            needed: size.width * size.height,
            got: image.len(),
        });
    }
    extract(spectrum, &camera, workspace)?;
    synthesize(
        &camera,
        spectrum.plan().dims(),
        spectrum.background(),
        workspace,
        image,
    )?;
    Ok(camera)
}
