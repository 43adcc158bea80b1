//! Picks the backend of a local/global solve: the CPU reference, the GPU, or the GPU when a
//! hardware one exists (`auto`). The one place that turns [`Backend`] into a [`LocalGlobal`].
//!
//! Imports `backend::cpu`, `gpu` (with the `gpu` feature) and the options; no method file.

use super::LocalGlobal;
use super::cpu::CpuArap;
use crate::error::Result;
use crate::geometry::Prepared;
use crate::methods::options::Backend;

/// An ARAP local/global backend on `choice`, holding `start` with vertex `fixed` pinned.
pub fn arap_backend(
    p: &Prepared,
    start: &[[f64; 2]],
    fixed: u32,
    choice: Backend,
    pre: super::Preconditioner,
) -> Result<Box<dyn LocalGlobal + Send>> {
    #[cfg(feature = "gpu")]
    {
        let gpu = match choice {
            Backend::Cpu => None,
            Backend::Gpu => Some(crate::gpu::GpuContext::shared(true)?),
            Backend::Auto => crate::gpu::GpuContext::shared(crate::gpu::software_allowed()).ok(),
        };
        if let Some(ctx) = gpu {
            let lim = crate::gpu::segments::Limits::of(ctx);
            return Ok(Box::new(crate::gpu::arap::GpuArap::preconditioned(
                ctx, p, start, fixed, &lim, pre,
            )?));
        }
    }
    #[cfg(not(feature = "gpu"))]
    let _ = pre;
    #[cfg(not(feature = "gpu"))]
    if choice == Backend::Gpu {
        return Err(no_gpu_feature());
    }
    Ok(Box::new(CpuArap::new(p, start, fixed)?))
}

/// The error of `--backend gpu` in a build without the `gpu` feature.
pub fn no_gpu_feature() -> crate::error::Error {
    crate::error::Error::Invalid(
        "this unfold was built without the `gpu` feature: --backend gpu and compare are not \
         available (rebuild with default features, or use --backend cpu)"
            .into(),
    )
}
