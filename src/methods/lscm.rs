//! Least squares conformal maps (Lévy, Petitjean, Ray and Maillot 2002), equal to ASAP.
//!
//! Imports `super::spec`, `super::options`, `geometry` (through `super::Prepared`), `solve` and
//! `error`; never `gpu`, `atlas` or the CLI.
//!
//! Minimises `E_C = Σ_t A_t ((a − d)² + (b + c)²) / 2` over the Jacobians `J_t = [[a, b], [c, d]]`,
//! i.e. `E_C = ½ E_D − A_uv`: half the Dirichlet energy (cotangent form, Pinkall and Polthier
//! 1993) minus the signed UV area, with two vertices pinned. With pins eliminated the Hessian is
//! symmetric positive definite and is solved with a sparse Cholesky factorisation.

use faer::Mat;

use super::options::UnwrapOptions;
use super::spec::{Ctx, Detail, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use super::{Prepared, diameter_pair};
use crate::error::{Error, MeshErrorKind, Result};
use crate::solve::cholesky::expand_order;
use crate::solve::{Cholesky, Layout, Triplets};

/// The LSCM result.
#[derive(Debug, Clone)]
pub struct Lscm {
    pub uv: Vec<[f64; 2]>,
    /// Vertices pinned at `(0, 0)` and `(d, 0)`.
    pub pins: (u32, u32),
    /// `d`, the 3D distance between the pins.
    pub pin_distance: f64,
}

/// Default pins: the two boundary vertices farthest apart in 3D (over all boundary loops).
pub fn default_pins(p: &Prepared) -> Result<(u32, u32)> {
    if p.topo.boundary_loops.is_empty() {
        return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
    }
    let ids: Vec<u32> = p.topo.boundary_loops.iter().flatten().copied().collect();
    match diameter_pair(&p.mesh.positions, &ids) {
        Some((i, j, d)) if d > 0.0 => Ok((i, j)),
        _ => Err(Error::Invalid(
            "LSCM needs two boundary vertices at distinct positions to pin".into(),
        )),
    }
}

/// Two pinned vertices of a least-squares map over the unknowns `u_i` at `2i`, `v_i` at
/// `2i + 1`: `a` at `(0, 0)`, `b` at `(d, 0)`, `d = |x_b − x_a|` (LSCM and the angle-based
/// LSCM of ABF share it).
pub(crate) struct TwoPins {
    pub a: u32,
    pub b: u32,
    pub d: f64,
    /// The free unknowns (all but the pins' four).
    pub layout: Layout,
}

impl TwoPins {
    /// `pins`, or [`default_pins`]; `what` names the method in errors.
    pub fn new(p: &Prepared, pins: Option<(u32, u32)>, what: &str) -> Result<TwoPins> {
        let n = p.mesh.num_vertices();
        let (a, b) = match pins {
            Some(pp) => pp,
            None => default_pins(p)?,
        };
        if a as usize >= n || b as usize >= n || a == b {
            return Err(Error::Invalid(format!(
                "{what} pins must be two distinct vertices below {n}; got {a},{b}"
            )));
        }
        let d = glam::DVec3::from_array(p.mesh.positions[a as usize])
            .distance(glam::DVec3::from_array(p.mesh.positions[b as usize]));
        if !(d > 0.0) {
            return Err(Error::Invalid(format!(
                "{what} pins {a} and {b} are at the same position"
            )));
        }
        let (ia, ib) = (2 * a as usize, 2 * b as usize);
        Ok(TwoPins {
            a,
            b,
            d,
            layout: Layout::new(2 * n, [ia, ia + 1, ib, ib + 1]),
        })
    }

    /// The value of pinned unknown `k`.
    pub fn value(&self, k: usize) -> f64 {
        if k / 2 == self.b as usize && k.is_multiple_of(2) {
            self.d
        } else {
            0.0
        }
    }

    /// Adds `val` to entry `(r, c)` of the full system: into `trip` between free unknowns, to
    /// the right-hand side where `c` is pinned.
    #[inline]
    pub fn add(&self, r: usize, c: usize, val: f64, trip: &mut Triplets, rhs: &mut Mat<f64>) {
        if let Some(rr) = self.layout.get(r) {
            match self.layout.get(c) {
                Some(cc) => trip.push(rr, cc, val),
                None => rhs[(rr, 0)] -= val * self.value(c),
            }
        }
    }

    /// Factors the assembled system (lower triangle in `trip`; eliminated vertex by vertex in
    /// `vertex_order`, if given), solves it with two refinement steps (least-squares maps of
    /// long, winding boundaries are ill-conditioned) and returns the UVs of all `n` vertices,
    /// pins included.
    pub fn solve(
        &self,
        trip: &Triplets,
        mut rhs: Mat<f64>,
        n: usize,
        what: &str,
        vertex_order: Option<&[usize]>,
    ) -> Result<Vec<[f64; 2]>> {
        let mut m = trip.build(self.layout.free)?;
        // The vertices' AMD order, both unknowns of a vertex together.
        let order = vertex_order.map(|o| expand_order(o, 2, |k| self.layout.get(k)));
        let (chol, _eps) = Cholesky::new_regularized_with(&mut m, order.as_deref()).map_err(|e| {
            Error::Solver(format!(
                "{what} system is not positive definite ({e}); is the component connected?"
            ))
        })?;
        chol.solve_refined(m.as_ref(), rhs.as_mut(), 2);
        let mut uv = vec![[0.0; 2]; n];
        for (i, x) in uv.iter_mut().enumerate() {
            for o in 0..2 {
                x[o] = match self.layout.get(2 * i + o) {
                    Some(r) => rhs[(r, 0)],
                    None => self.value(2 * i + o),
                };
            }
        }
        if uv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
            return Err(Error::Solver(format!(
                "{what} produced a non-finite solution"
            )));
        }
        Ok(uv)
    }
}

/// Every entry of the LSCM Hessian of `E_C = ½ E_D − A_uv` over the unknowns `u_i` at `2i`,
/// `v_i` at `2i + 1`, given to `add(row, col, value)` (both triangles of the symmetric matrix):
/// the cotangent Dirichlet part for `u` and `v`, minus the signed-area part.
pub fn conformal_hessian(p: &Prepared, mut add: impl FnMut(usize, usize, f64)) {
    for (t, tri) in p.mesh.triangles.iter().enumerate() {
        let c = p.cot.w[t];
        let s = p.cot.area_scale(t);
        for k in 0..3 {
            // Dirichlet part: edge (i, j) opposite corner k, Hessian weight c_k / 2, for u and v.
            let (i, j) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
            let w = 0.5 * c[k];
            for o in 0..2 {
                let (ri, rj) = (2 * i + o, 2 * j + o);
                add(ri, ri, w);
                add(rj, rj, w);
                add(ri, rj, -w);
                add(rj, ri, -w);
            }
            // Signed-area part −s·A_uv, A_uv = ½ Σ_{edges i→j} (u_i v_j − u_j v_i).
            let (i, j) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
            let h = 0.5 * s;
            add(2 * i, 2 * j + 1, -h);
            add(2 * j + 1, 2 * i, -h);
            add(2 * j, 2 * i + 1, h);
            add(2 * i + 1, 2 * j, h);
        }
    }
}

/// LSCM with `pins.0` at `(0, 0)` and `pins.1` at `(d, 0)`, `d = |x_pin1 − x_pin0|`.
pub fn lscm(p: &Prepared, pins: Option<(u32, u32)>) -> Result<Lscm> {
    if p.topo.boundary_loops.is_empty() {
        return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
    }
    let pins = TwoPins::new(p, pins, "LSCM")?;
    let mut trip = Triplets::new(true);
    let mut rhs = Mat::<f64>::zeros(pins.layout.free, 1);
    conformal_hessian(p, |r, c, v| pins.add(r, c, v, &mut trip, &mut rhs));
    let uv = pins.solve(&trip, rhs, p.mesh.num_vertices(), "LSCM", p.vertex_order())?;
    Ok(Lscm {
        uv,
        pins: (pins.a, pins.b),
        pin_distance: pins.d,
    })
}
/// LSCM as a method.
pub struct LscmMethod;
pub static LSCM: LscmMethod = LscmMethod;

impl MethodSpec for LscmMethod {
    fn name(&self) -> &'static str {
        "lscm"
    }
    /// ASAP is LSCM: the closest-similarity energy is the conformal energy.
    fn aliases(&self) -> &'static [&'static str] {
        &["asap"]
    }
    fn help(&self) -> &'static str {
        "Least squares conformal maps (Lévy et al. 2002); asap is the same energy"
    }
    fn label(&self) -> &'static str {
        "LSCM"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs::default()
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Conformal
    }
    /// The relaxed Tutte map: positive weights, one solve.
    fn fallback(&self) -> Option<super::options::Method> {
        Some(super::options::Method::Tutte(super::options::TutteWeights::Relaxed))
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        let l = lscm(p, ctx.pins)?;
        ctx.solve_done();
        Ok(MethodOutput {
            uv: l.uv,
            detail: Detail::Pins(l.pins),
            ..Default::default()
        })
    }
}
