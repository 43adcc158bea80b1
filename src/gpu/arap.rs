//! ARAP local/global on the GPU: the same algorithm as the CPU reference
//! ([`crate::backend::CpuArap`]), with the local step, the right-hand-side gather and a
//! Jacobi-PCG global solve (warm-started from the previous solution) as WGSL kernels in f32.
//!
//! Precision: UVs are stored relative to the fixed vertex (so the pinned term vanishes and
//! coordinates stay near the origin); the CG's true residual is evaluated in difference form
//! ([`super::residual`]), so its rounding noise scales with the edge lengths, not with the
//! coordinates; the per-triangle energies are summed on the host in f64.

use super::GpuContext;
use super::buffers;
use super::fixed::Fixed;
use super::local_step::{LocalBinding, LocalInputs, LocalStep};
use super::pcg::{self, Mail};
use super::program::Res;
use super::program::{Bind, Params, Program};
use super::residual;
use super::residual::ResidualParams;
use super::rhs::{self, Incidence};
use super::segments::Limits;
use super::spmv::{self, Csr};
use crate::backend::cpu::ArapSystem;
use crate::backend::{LocalGlobal, SolveInfo};
use crate::error::{GpuError, Result};
use crate::methods::Prepared;

/// How many dispatches one pass of each kernel takes: 1 each unless arrays exceed the largest
/// storage binding and are bound a range at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Splits {
    pub triangle_ranges: usize,
    pub csr_row_ranges: usize,
    pub gather_dispatches: usize,
}

/// Wall-clock seconds spent per phase (each phase ends with a wait, so they add up).
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct PhaseTimes {
    pub local: f64,
    pub rhs: f64,
    /// CG including its status readbacks and the scatter of the solution.
    pub cg: f64,
    /// Energy readbacks.
    pub readback: f64,
    pub cg_iterations: usize,
    pub global_steps: usize,
}

pub struct GpuArap {
    ctx: &'static GpuContext,
    local: LocalStep,
    local_b: LocalBinding,
    spmv: Program,
    residual: Program,
    rhs: Program,
    pcg: Program,
    uv: wgpu::Buffer,
    /// The CG's correction `d` (bound in the groups; kept for clarity of ownership).
    _d: wgpu::Buffer,
    b: wgpu::Buffer,
    mail: wgpu::Buffer,
    n_free: usize,
    spmv_p: Vec<(wgpu::BindGroup, (u32, u32))>,
    residual_g: Vec<(wgpu::BindGroup, (u32, u32))>,
    rhs_g: Vec<(wgpu::BindGroup, (u32, u32))>,
    apply_g: (wgpu::BindGroup, (u32, u32)),
    fixed: Fixed,
    /// Vertex of each free row.
    row_vertex: Vec<u32>,
    splits: Splits,
    pcg_g: wgpu::BindGroup,
    rows256: (u32, u32),
    n_vertices: usize,
    n_tri: usize,
    origin: [f64; 2],
    inv_area: f64,
    tol: f32,
    max_iter: u32,
    times: PhaseTimes,
    _keep: Vec<wgpu::Buffer>,
}

impl GpuArap {
    /// Uploads the mesh and the start map to `ctx`'s device (binding limits from
    /// [`Limits::of`]).
    pub fn new(
        ctx: &'static GpuContext,
        p: &Prepared,
        start: &[[f64; 2]],
        fixed: u32,
    ) -> Result<GpuArap> {
        GpuArap::with_limits(ctx, p, start, fixed, &Limits::of(ctx))
    }

    /// As [`GpuArap::new`], with arrays larger than `lim.binding` bytes bound a range at a
    /// time ([`super::segments`]); the arithmetic and its order do not change.
    pub fn with_limits(
        ctx: &'static GpuContext,
        p: &Prepared,
        start: &[[f64; 2]],
        fixed: u32,
        lim: &Limits,
    ) -> Result<GpuArap> {
        let n = p.mesh.num_vertices();
        if fixed as usize >= n || start.len() != n {
            return Err(crate::Error::Invalid(
                "GPU ARAP: start map or fixed vertex out of range".into(),
            ));
        }
        let origin = start[fixed as usize];
        let shifted: Vec<[f64; 2]> = start
            .iter()
            .map(|x| [x[0] - origin[0], x[1] - origin[1]])
            .collect();
        let sys = ArapSystem::new(p, &shifted, fixed)?;
        let csr = Csr::from_lower(sys.matrix.as_ref());
        let inc = Incidence::new(&sys);
        let nf = sys.layout.free as u32;
        // Fixed point for UVs up to 2^20 times the start map's or the surface's extent.
        let extent = shifted
            .iter()
            .map(|x| x[0].abs().max(x[1].abs()))
            .fold(bbox_extent(&p.mesh.positions), f64::max);
        let fx = Fixed::for_extent(extent);
        let pinned: Vec<[f32; 2]> = sys
            .pinned_rhs
            .iter()
            .map(|x| [x[0] as f32, x[1] as f32])
            .collect();
        let inv_diag: Vec<f32> = csr
            .diag
            .iter()
            .map(|&d| if d != 0.0 { 1.0 / d } else { 0.0 })
            .collect();

        let local = LocalStep::new(ctx)?;
        let uv = buffers::storage(ctx, "uv", &fx.encode_uv(&shifted))?;
        // Per-vertex and per-row vectors bind whole.
        lim.check_whole("per-vertex UVs", 16 * n as u64)?;
        let local_b = local.bind(ctx, &LocalInputs::from_prepared(p), &uv, fx, lim)?;
        let spmv = spmv::program(ctx)?;
        let residual = residual::program(ctx)?;
        let rhs = Program::new(
            ctx,
            "rhs",
            rhs::SHADER,
            &[
                Bind::Uniform,
                Bind::Read,
                Bind::Read,
                Bind::Read,
                Bind::Read,
                Bind::ReadWrite,
            ],
            &["gather"],
        )?;
        let pcg = Program::new(
            ctx,
            "pcg",
            pcg::SHADER,
            &[
                Bind::Uniform,
                Bind::Read,
                Bind::ReadWrite,
                Bind::ReadWrite,
                Bind::ReadWrite,
                Bind::Read,
                Bind::ReadWrite,
                Bind::Read,
                Bind::ReadWrite,
                Bind::ReadWrite,
            ],
            &[
                "init_residual",
                "dot_bb",
                "dot_pap",
                "reduce_init",
                "reduce_bb",
                "reduce_pap",
                "update_xr",
                "reduce_rz",
                "update_p",
            ],
        )?;
        let rows64 = buffers::dispatch_size(ctx, nf, 64);
        let rows256 = buffers::dispatch_size(ctx, nf, 256);
        let n_partials = rows256.0 * rows256.1;
        let max_iter = 2000u32;
        let p256 = buffers::uniform(
            ctx,
            "params256",
            &Params {
                n: nf,
                row_stride: rows256.0 * 256,
                a: n_partials,
                b: max_iter,
            },
        )?;
        let row_ptr = buffers::storage(ctx, "row_ptr", &csr.row_ptr)?;
        let col = buffers::storage(ctx, "col", &csr.col)?;
        let val = buffers::storage(ctx, "val", &csr.val)?;
        let diag = buffers::storage(ctx, "diag", &csr.diag)?;
        let row_sum = buffers::storage(ctx, "row_sum", &csr.row_sum)?;
        let x = buffers::storage_zeroed::<[f32; 2]>(ctx, "d", nf as usize)?;
        let r = buffers::storage_zeroed::<[f32; 2]>(ctx, "r", nf as usize)?;
        let pb = buffers::storage_zeroed::<[f32; 2]>(ctx, "p", nf as usize)?;
        let ap = buffers::storage_zeroed::<[f32; 2]>(ctx, "ap", nf as usize)?;
        let z = buffers::storage_zeroed::<[f32; 2]>(ctx, "z", nf as usize)?;
        let b = buffers::storage_zeroed::<[f32; 2]>(ctx, "b", nf as usize)?;
        let invd = buffers::storage(ctx, "inv_diag", &inv_diag)?;
        let partials = buffers::storage_zeroed::<[f32; 4]>(ctx, "partials", n_partials as usize)?;
        lim.check_whole("CG partial sums", 16 * n_partials as u64)?;
        let mail = buffers::storage(ctx, "mail", &[Mail::default()])?;
        let cptr = buffers::storage(ctx, "corner_ptr", &inc.corner_ptr)?;
        let corners = buffers::storage(ctx, "corners", &inc.corners)?;
        let pinned_b = buffers::storage(ctx, "pinned", &pinned)?;
        let mut uniforms = Vec::new();

        // SpMV and the residual: one dispatch per row range whose CSR entries bind.
        let (mut spmv_p, mut residual_g) = (Vec::new(), Vec::new());
        let csr_ranges = lim.by_rows(&csr.row_ptr, 4)?;
        for rr in &csr_ranges {
            let groups = buffers::dispatch_size(ctx, rr.rows.len() as u32, 64);
            let rp = ResidualParams {
                n: rr.rows.len() as u32,
                row_stride: groups.0 * 64,
                row0: rr.rows.start,
                e_base: rr.base,
                fixed_vertex: fixed,
                inv_scale: fx.inv_scale(),
                scale: fx.scale(),
                _pad: 0,
            };
            // spmv.wgsl reads the first four fields of the same uniform.
            let params = buffers::uniform(ctx, "rows params", &rp)?;
            let (colr, valr) = (
                Res::items(&col, rr.base..rr.end, 4),
                Res::items(&val, rr.base..rr.end, 4),
            );
            use Res::Whole as W;
            spmv_p.push((
                spmv.bind_res(
                    ctx,
                    &[
                        W(&params),
                        W(&row_ptr),
                        colr,
                        valr,
                        W(&diag),
                        W(&pb),
                        W(&ap),
                    ],
                )?,
                groups,
            ));
            // The residual's rounding scale goes into `ap`, free until the first CG iteration.
            residual_g.push((
                residual.bind_res(
                    ctx,
                    &[
                        W(&params),
                        W(&row_ptr),
                        colr,
                        valr,
                        W(&row_sum),
                        W(&uv),
                        W(&b),
                        W(&r),
                        W(&ap),
                        W(&x),
                    ],
                )?,
                groups,
            ));
            uniforms.push(params);
        }

        // The gather: one dispatch per (triangle range of q, row range of corners).
        let q_ranges = lim.by_items(p.mesh.num_triangles() as u32, 24)?;
        let corner_rows = lim.by_rows(&inc.corner_ptr, 4)?;
        let rhs_bind =
            |params: &wgpu::Buffer, cr: &super::segments::RowRange, qr: std::ops::Range<u32>| {
                use Res::Whole as W;
                rhs.bind_res(
                    ctx,
                    &[
                        W(params),
                        W(&cptr),
                        Res::items(&corners, cr.base..cr.end, 4),
                        Res::items(&local_b.q, 3 * qr.start..3 * qr.end, 8),
                        W(&pinned_b),
                        W(&b),
                    ],
                )
            };
        let mut rhs_g = Vec::new();
        for (k, qr) in q_ranges.iter().enumerate() {
            for cr in &corner_rows {
                let groups = buffers::dispatch_size(ctx, cr.rows.len() as u32, 64);
                let params = buffers::uniform(
                    ctx,
                    "gather params",
                    &rhs::GatherParams {
                        n: cr.rows.len() as u32,
                        row_stride: groups.0 * 64,
                        row0: cr.rows.start,
                        e_base: cr.base,
                        t0: qr.start,
                        t1: qr.end,
                        first: (k == 0) as u32,
                        _pad: 0,
                    },
                )?;
                rhs_g.push((rhs_bind(&params, cr, qr.clone())?, groups));
                uniforms.push(params);
            }
        }
        // `apply` reads per-row arrays only; its ranged bindings are any valid ones.
        let first = &csr_ranges[0];
        let apply_params = buffers::uniform(
            ctx,
            "apply params",
            &ResidualParams {
                n: nf,
                row_stride: rows64.0 * 64,
                fixed_vertex: fixed,
                inv_scale: fx.inv_scale(),
                scale: fx.scale(),
                ..Default::default()
            },
        )?;
        let apply_g = (
            residual.bind_res(
                ctx,
                &[
                    Res::Whole(&apply_params),
                    Res::Whole(&row_ptr),
                    Res::items(&col, first.base..first.end, 4),
                    Res::items(&val, first.base..first.end, 4),
                    Res::Whole(&row_sum),
                    Res::Whole(&uv),
                    Res::Whole(&b),
                    Res::Whole(&r),
                    Res::Whole(&ap),
                    Res::Whole(&x),
                ],
            )?,
            rows64,
        );
        uniforms.push(apply_params);
        for (label, bytes) in [
            ("CG vectors", 8 * nf as u64),
            ("row pointers", 4 * (nf as u64 + 1)),
        ] {
            lim.check_whole(label, bytes)?;
        }
        let pcg_g = pcg.bind(
            ctx,
            &[&p256, &b, &x, &r, &pb, &ap, &z, &invd, &partials, &mail],
        )?;
        let splits = Splits {
            triangle_ranges: local_b.segments(),
            csr_row_ranges: spmv_p.len(),
            gather_dispatches: rhs_g.len(),
        };
        Ok(GpuArap {
            ctx,
            local,
            local_b,
            spmv,
            residual,
            rhs,
            pcg,
            uv,
            _d: x,
            b: b.clone(),
            mail,
            n_free: nf as usize,
            spmv_p,
            residual_g,
            rhs_g,
            apply_g,
            splits,
            fixed: fx,
            row_vertex: inc.row_vertex.clone(),
            pcg_g,
            rows256,
            n_vertices: n,
            n_tri: p.mesh.num_triangles(),
            origin,
            inv_area: if sys.total_area > 0.0 {
                1.0 / sys.total_area
            } else {
                0.0
            },
            tol: pcg::DEFAULT_TOL,
            max_iter,
            times: PhaseTimes::default(),
            _keep: [
                vec![
                    p256, row_ptr, col, val, diag, row_sum, r, pb, ap, z, b, invd, partials, cptr,
                    corners, pinned_b,
                ],
                uniforms,
            ]
            .concat(),
        })
    }

    /// Dispatches per kernel pass (more than 1 where arrays were split to fit a binding).
    pub fn splits(&self) -> Splits {
        self.splits
    }

    /// Time spent per phase so far.
    pub fn times(&self) -> PhaseTimes {
        self.times
    }

    /// The CG stopping target (relative residual per column).
    pub fn set_tolerance(&mut self, tol: f32) {
        self.tol = tol;
    }

    fn submit(&self, label: &str, f: impl FnOnce(&mut wgpu::ComputePass<'_>)) -> Result<()> {
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(label),
                timestamp_writes: None,
            });
            f(&mut pass);
        }
        self.ctx
            .checked(label, || self.ctx.queue.submit([enc.finish()]))?;
        Ok(())
    }

    fn read_mail(&self) -> Result<Mail> {
        Ok(buffers::read::<Mail>(self.ctx, &self.mail, 1)?[0])
    }
}

impl LocalGlobal for GpuArap {
    fn local_step(&mut self) -> Result<f64> {
        let t = std::time::Instant::now();
        self.submit("local step", |pass| self.local.encode(pass, &self.local_b))?;
        self.ctx.wait("local step")?;
        self.times.local += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let e: Vec<f32> = buffers::read(self.ctx, &self.local_b.energy, self.n_tri)?;
        self.times.readback += t.elapsed().as_secs_f64();
        Ok(e.iter().map(|&x| x as f64).sum::<f64>() * self.inv_area)
    }

    fn global_step(&mut self) -> Result<SolveInfo> {
        let mail0 = Mail {
            tol2: self.tol * self.tol,
            eta2: pcg::ETA * pcg::ETA,
            ..Default::default()
        };
        self.ctx
            .queue
            .write_buffer(&self.mail, 0, bytemuck::bytes_of(&mail0));
        let (r256, one) = (self.rows256, (1, 1));
        let t = std::time::Instant::now();
        self.submit("rhs", |pass| {
            self.rhs.dispatch_all(pass, "gather", &self.rhs_g)
        })?;
        self.ctx.wait("rhs")?;
        self.times.rhs += t.elapsed().as_secs_f64();
        let t_cg = std::time::Instant::now();
        self.submit("pcg start", |pass| {
            self.residual.dispatch_all(pass, "main", &self.residual_g);
            self.pcg.dispatch(pass, "dot_bb", &self.pcg_g, r256);
            self.pcg.dispatch(pass, "reduce_bb", &self.pcg_g, one);
            self.pcg.dispatch(pass, "init_residual", &self.pcg_g, r256);
            self.pcg.dispatch(pass, "reduce_init", &self.pcg_g, one);
        })?;
        let mut mail = self.read_mail()?;
        let mut submits = 0;
        let mut total = 0u32;
        let mut restarts = 0;
        loop {
            while mail.done == 0 {
                self.submit("pcg iterations", |pass| {
                    for _ in 0..pcg::ITERATIONS_PER_SUBMIT {
                        self.spmv.dispatch_all(pass, "main", &self.spmv_p);
                        self.pcg.dispatch(pass, "dot_pap", &self.pcg_g, r256);
                        self.pcg.dispatch(pass, "reduce_pap", &self.pcg_g, one);
                        self.pcg.dispatch(pass, "update_xr", &self.pcg_g, r256);
                        self.pcg.dispatch(pass, "reduce_rz", &self.pcg_g, one);
                        self.pcg.dispatch(pass, "update_p", &self.pcg_g, r256);
                    }
                })?;
                mail = self.read_mail()?;
                submits += 1;
                if submits > 4 * (self.max_iter / pcg::ITERATIONS_PER_SUBMIT + 2) {
                    return Err(GpuError::Other("PCG did not report completion".into()).into());
                }
            }
            total += mail.iters;
            // u += d in fixed point. The f32 recurrence residual drifts from the true one on
            // ill-conditioned systems: recompute r = b − A u and solve for a further correction
            // until the true residual meets the target (iterative refinement).
            self.submit("pcg apply", |pass| {
                self.residual
                    .dispatch(pass, "apply", &self.apply_g.0, self.apply_g.1)
            })?;
            if restarts == pcg::MAX_RESTARTS || mail.iters >= self.max_iter {
                break;
            }
            restarts += 1;
            self.submit("pcg restart", |pass| {
                self.residual.dispatch_all(pass, "main", &self.residual_g);
                self.pcg.dispatch(pass, "init_residual", &self.pcg_g, r256);
                self.pcg.dispatch(pass, "reduce_init", &self.pcg_g, one);
            })?;
            mail = self.read_mail()?;
            if mail.done != 0 {
                break;
            }
        }
        self.ctx.wait("pcg apply")?;
        self.times.cg += t_cg.elapsed().as_secs_f64();
        self.times.cg_iterations += total as usize;
        self.times.global_steps += 1;
        let rel = |c: usize| {
            if mail.bb[c] > 0.0 {
                (mail.rr[c] / mail.bb[c]).sqrt() as f64
            } else {
                0.0
            }
        };
        Ok(SolveInfo {
            iterations: total as usize,
            residual: rel(0).max(rel(1)),
        })
    }

    fn energy(&mut self) -> Result<f64> {
        self.local_step()
    }

    fn read_uv(&mut self, out: &mut [[f64; 2]]) -> Result<()> {
        let uv: Vec<[u32; 4]> = buffers::read(self.ctx, &self.uv, self.n_vertices)?;
        for (o, u) in out.iter_mut().zip(self.fixed.decode_uv(&uv)) {
            *o = [u[0] + self.origin[0], u[1] + self.origin[1]];
        }
        Ok(())
    }

    fn name(&self) -> String {
        format!("gpu ({})", self.ctx.describe())
    }
}

impl GpuArap {
    /// The current solution of the free rows (relative to the fixed vertex), from the
    /// fixed-point UVs.
    pub fn read_solution(&self) -> Result<Vec<[f64; 2]>> {
        let uv: Vec<[u32; 4]> = buffers::read(self.ctx, &self.uv, self.n_vertices)?;
        let uv = self.fixed.decode_uv(&uv);
        Ok(self.row_vertex.iter().map(|&v| uv[v as usize]).collect())
    }

    /// The fixed-point format of the UVs.
    pub fn fixed(&self) -> Fixed {
        self.fixed
    }
    /// The right-hand side of the last global step.
    pub fn read_rhs(&self) -> Result<Vec<[f32; 2]>> {
        buffers::read(self.ctx, &self.b, self.n_free)
    }
    /// The per-triangle rotated edges `q` of the last local step.
    pub fn read_q(&self) -> Result<Vec<[f32; 2]>> {
        buffers::read(self.ctx, &self.local_b.q, 3 * self.n_tri)
    }
}

/// Largest absolute coordinate of `pos` (the scale of an isometric flattening).
fn bbox_extent(pos: &[[f64; 3]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for x in pos {
        for c in 0..3 {
            lo[c] = lo[c].min(x[c]);
            hi[c] = hi[c].max(x[c]);
        }
    }
    (0..3)
        .map(|c| hi[c] - lo[c])
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max)
}
