//! Boundary first flattening as a method (Sawhney and Crane 2017): a disk by
//! [`super::bff_disk`] (boundary lengths kept, or onto a circle or polygon), a closed genus-0
//! component through cones by [`super::bff_cones`].
//!
//! Imports `super::{spec, options, bff_disk, bff_cones}`, `distortion` (the flip count) and
//! `error`; never `gpu`, `atlas` or the CLI.

pub use super::bff_disk::{Bff, BffTarget, bff, bff_to};

use super::Prepared;
use super::options::{BffBoundary, UnwrapOptions};
use super::spec::{Ctx, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use crate::error::{Error, Result};

/// BFF as a method.
pub struct BffMethod;
pub static BFF: BffMethod = BffMethod;

impl MethodSpec for BffMethod {
    fn name(&self) -> &'static str {
        "bff"
    }
    fn help(&self) -> &'static str {
        "Boundary first flattening (Sawhney and Crane 2017): conformal, boundary lengths kept; closed genus-0 meshes through cones"
    }
    fn label(&self) -> &'static str {
        "BFF"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs {
            one_boundary_loop: true,
            closed_too: true,
            ..Needs::default()
        }
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Conformal
    }
    /// Free-boundary conformal too.
    fn fallback(&self) -> Option<super::options::Method> {
        Some(super::options::Method::Lscm)
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        if p.topo.boundary_loops.is_empty() {
            // A closed component: through cones ([`super::bff_cones`]).
            let o = &ctx.opts.orbifold;
            let c = super::bff_cones::bff_cones(p, &o.cones, o.max_cones, o.area_target)?;
            ctx.solve_done();
            return Ok(MethodOutput {
                uv: c.uv,
                cut: Some(c.cut),
                orbifold: Some(c.report),
                ..Default::default()
            });
        }
        let target = match ctx.opts.orbifold.bff_boundary {
            BffBoundary::Lengths => BffTarget::Scale(None),
            BffBoundary::Circle => BffTarget::Circle,
            BffBoundary::Polygon => BffTarget::Polygon(&ctx.corners),
        };
        if let (BffTarget::Polygon(c), Some(bnd)) = (target, p.topo.boundary_loops.first()) {
            // Named by input index here; `bff_to` only knows the component's.
            if let Some(i) = c.iter().position(|v| !bnd.contains(v)) {
                return Err(Error::Invalid(format!(
                    "BFF polygon corner {} is not a boundary vertex",
                    ctx.opts.orbifold.corners[i]
                )));
            }
        }
        let o = &ctx.opts.orbifold;
        let b = bff_to(p, target, o.bff_extension, o.bff_shift)?;
        if !matches!(target, BffTarget::Scale(_)) {
            // A circle or polygon far from the disk's own shape crowds vertices together
            // beyond f64 (a maze: the scale factor spans e^±700); say so rather than write
            // collapsed triangles.
            let bad = crate::distortion::non_positive_triangles(&p.mesh.triangles, &b.uv);
            if bad > 0 {
                let (lo, hi) = b
                    .scale
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(l, h), &u| (l.min(u), h.max(u)));
                return Err(Error::Solver(format!(
                    "BFF onto a {}: {bad} triangles collapse or flip (scale factor from \
                     e^{lo:.1} to e^{hi:.1}: the boundary is too far from that shape)",
                    if let BffTarget::Circle = target {
                        "circle"
                    } else {
                        "polygon"
                    }
                )));
            }
        }
        ctx.solve_done();
        Ok(MethodOutput {
            uv: b.uv,
            ..Default::default()
        })
    }
}
