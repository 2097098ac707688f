//! `fvr info`: what a volume is and what rendering it takes.

use super::Global;
use crate::cli::InfoCmd;
use crate::failure::Failure;
use crate::geometry::largest_default_size;
use crate::pipeline;
use crate::report::{
    InfoMemory, InfoReport, InputReport, MemoryReport, PlanReport, PrecisionMemory, Report,
};
use fvr_core::{ImageSize, PlanRequest, Precision};

pub fn run(cmd: &InfoCmd, g: Global) -> Result<(), Failure> {
    let src = pipeline::load(&cmd.input, g.progress())?;
    // Of the volume as rendered (after any resampling): what `--background auto` splits off
    // (for a scene, of its first emission volume).
    let (median, spectra) = match &src.scene {
        Some(e) => (
            pipeline::border_median(&e.volumes[0], src.dims),
            e.volumes.len(),
        ),
        None => (pipeline::border_median(&src.data, src.dims), 1),
    };
    let req = PlanRequest::default();
    let precision = cmd.precision;
    let (render, render_error) = match pipeline::plan(src.dims, &req, precision) {
        Ok(plan) => {
            let side = largest_default_size(src.dims);
            let size = ImageSize {
                width: side,
                height: side,
            };
            // The buffers' sizes depend on the grid and the format only, so one plan gives
            // every precision's.
            let by_precision = Precision::ALL
                .into_iter()
                .map(|p| PrecisionMemory {
                    precision: p.name(),
                    memory: MemoryReport::of(plan.memory_as(size, p), spectra),
                })
                .collect();
            let m = InfoMemory {
                tolerance: req.tolerance,
                image_size: [side, side],
                precision: precision.name(),
                plan: PlanReport::new(&plan, None, false),
                memory: MemoryReport::of(plan.memory_as(size, precision), spectra),
                by_precision,
            };
            (Some(m), None)
        }
        Err(e) => (None, Some(e.message().to_string())),
    };
    InfoReport {
        command: "info",
        input: InputReport::new(&src),
        border_median: median,
        render,
        render_error,
    }
    .answer(g.json);
    Ok(())
}
