//! Least squares conformal maps (Lévy, Petitjean, Ray and Maillot 2002), equal to ASAP.
//!
//! Minimises `E_C = Σ_t A_t ((a − d)² + (b + c)²) / 2` over the Jacobians `J_t = [[a, b], [c, d]]`,
//! i.e. `E_C = ½ E_D − A_uv`: half the Dirichlet energy (cotangent form, Pinkall and Polthier
//! 1993) minus the signed UV area, with two vertices pinned. With pins eliminated the Hessian is
//! symmetric positive definite and is solved with a sparse Cholesky factorisation.

use faer::Mat;

use super::{Prepared, diameter_pair};
use crate::error::{Error, MeshErrorKind, Result};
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

/// LSCM with `pins.0` at `(0, 0)` and `pins.1` at `(d, 0)`, `d = |x_pin1 − x_pin0|`.
pub fn lscm(p: &Prepared, pins: Option<(u32, u32)>) -> Result<Lscm> {
    let n = p.mesh.num_vertices();
    if p.topo.boundary_loops.is_empty() {
        return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
    }
    let (a, b) = match pins {
        Some(pp) => pp,
        None => default_pins(p)?,
    };
    if a as usize >= n || b as usize >= n || a == b {
        return Err(Error::Invalid(format!(
            "LSCM pins must be two distinct vertices below {n}; got {a},{b}"
        )));
    }
    let (xa, xb) = (p.mesh.positions[a as usize], p.mesh.positions[b as usize]);
    let d = ((xa[0] - xb[0]).powi(2) + (xa[1] - xb[1]).powi(2) + (xa[2] - xb[2]).powi(2)).sqrt();
    if !(d > 0.0) {
        return Err(Error::Invalid(format!(
            "LSCM pins {a} and {b} are at the same position"
        )));
    }
    // Unknowns: u_i at 2i, v_i at 2i + 1.
    let pinned_val = |k: usize| -> f64 {
        let v = k / 2;
        if v == b as usize && k.is_multiple_of(2) {
            d
        } else {
            0.0
        }
    };
    let layout = Layout::new(
        2 * n,
        [
            2 * a as usize,
            2 * a as usize + 1,
            2 * b as usize,
            2 * b as usize + 1,
        ],
    );
    let mut trip = Triplets::new(true);
    let mut rhs = Mat::<f64>::zeros(layout.free, 1);
    let add = |r: usize, c: usize, val: f64, trip: &mut Triplets, rhs: &mut Mat<f64>| {
        if let Some(rr) = layout.get(r) {
            match layout.get(c) {
                Some(cc) => trip.push(rr, cc, val),
                None => rhs[(rr, 0)] -= val * pinned_val(c),
            }
        }
    };
    for (t, tri) in p.mesh.triangles.iter().enumerate() {
        let c = p.cot.w[t];
        let s = p.cot.area_scale(t);
        for k in 0..3 {
            // Dirichlet part: edge (i, j) opposite corner k, Hessian weight c_k / 2, for u and v.
            let (i, j) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
            let w = 0.5 * c[k];
            for o in 0..2 {
                let (ri, rj) = (2 * i + o, 2 * j + o);
                add(ri, ri, w, &mut trip, &mut rhs);
                add(rj, rj, w, &mut trip, &mut rhs);
                add(ri, rj, -w, &mut trip, &mut rhs);
                add(rj, ri, -w, &mut trip, &mut rhs);
            }
            // Signed-area part −s·A_uv, A_uv = ½ Σ_{edges i→j} (u_i v_j − u_j v_i).
            let (i, j) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
            let h = 0.5 * s;
            add(2 * i, 2 * j + 1, -h, &mut trip, &mut rhs);
            add(2 * j + 1, 2 * i, -h, &mut trip, &mut rhs);
            add(2 * j, 2 * i + 1, h, &mut trip, &mut rhs);
            add(2 * i + 1, 2 * j, h, &mut trip, &mut rhs);
        }
    }
    let mut m = trip.build(layout.free)?;
    let (chol, _eps) = Cholesky::new_regularized(&mut m).map_err(|e| {
        Error::Solver(format!(
            "LSCM system is not positive definite ({e}); is the component connected?"
        ))
    })?;
    // Two refinement steps: LSCM systems of long, winding boundaries are ill-conditioned.
    chol.solve_refined(m.as_ref(), rhs.as_mut(), 2);
    let mut uv = vec![[0.0; 2]; n];
    for i in 0..n {
        for o in 0..2 {
            uv[i][o] = match layout.get(2 * i + o) {
                Some(r) => rhs[(r, 0)],
                None => pinned_val(2 * i + o),
            };
        }
    }
    if uv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
        return Err(Error::Solver("LSCM produced a non-finite solution".into()));
    }
    Ok(Lscm {
        uv,
        pins: (a, b),
        pin_distance: d,
    })
}
