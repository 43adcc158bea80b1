//! The distortion and injectivity summary of a UV map ([`Metrics`]): area-weighted means of the
//! per-triangle energies of [`Energy`], extreme singular values, flips and the injectivity
//! checks.
//!
//! Imports nothing above `geometry::` and `mesh::`.

use super::energy::Energy;
use super::injectivity::{LocalInjectivity, boundary_crossings, boundary_edges, local_injectivity};
use super::{CHUNK, TriEval, eval_triangle};
use crate::geometry::Frames;
use crate::mesh::{Mesh, Topology};
use rayon::prelude::*;

/// Distortion and injectivity summary of a UV map.
///
/// Energies are area-weighted means over the non-degenerate triangles (weights: 3D areas,
/// normalised by their total), written with the signed singular values `s1 >= |s2|` of each
/// triangle's Jacobian. With no non-degenerate triangle the means are 0 and the barrier energies
/// `None`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Metrics {
    /// As-rigid-as-possible energy [`Energy::Arap`], `(s1 − 1)² + (s2 − 1)²` (Liu et al. 2008),
    /// at the map's own scale; 0 for isometries. JSON key `arap`.
    #[serde(rename = "arap")]
    pub arap_energy: f64,
    /// Conformal energy `(s1 − s2)² / 2`, LSCM's energy (Lévy et al. 2002) with signed `s2`;
    /// 0 for similarities.
    pub conformal: f64,
    /// `|ln(s1 s2)|`, area-weighted mean over the non-flipped triangles with `s1 s2 > 0` (and
    /// normalised by *their* area; 0 if there are none); 0 for area-preserving maps.
    pub area_distortion: f64,
    /// [`area_distortion`](Self::area_distortion) at the best uniform scale of the UVs,
    /// `min_c mean |ln(s1 s2) − c|` ([`best_scale_log_area`]): 0 for maps that preserve area up
    /// to one scale, so maps of different sizes compare.
    pub area_distortion_best_scale: f64,
    /// MIPS energy `s1/s2 + s2/s1` (Hormann and Greiner 2000); 2 for similarities.
    pub mips: Option<f64>,
    /// Advanced MIPS (Fu, Liu and Guo 2015) with α = 1/2 and exponent scale 1:
    /// `exp(α·(s1/s2 + s2/s1)/2 + (1 − α)·(s1 s2 + 1/(s1 s2))/2)`; `e` for isometries.
    pub amips: Option<f64>,
    /// Symmetric Dirichlet energy `s1² + s2² + s1⁻² + s2⁻²` (Smith and Schaefer 2015); 4 for
    /// isometries.
    pub symmetric_dirichlet: Option<f64>,
    /// Largest singular value `s1` over the non-degenerate triangles (0 if none). JSON key
    /// `max_stretch`.
    #[serde(rename = "max_stretch")]
    pub max_sigma: f64,
    /// Smallest (signed) `s2` over the non-degenerate triangles (0 if none).
    pub min_singular: f64,
    /// Triangles with negative signed UV area (degenerate ones included).
    pub flipped: usize,
    /// Degenerate 3D triangles (no Jacobian).
    pub degenerate: usize,
    pub triangles: usize,
    /// Sum of the signed UV areas.
    pub uv_area: f64,
    /// Sum of the 3D areas.
    pub area_3d: f64,
    pub local_injectivity: LocalInjectivity,
    /// Intersecting pairs of UV boundary edges (see [`boundary_crossings`]).
    pub boundary_crossings: usize,
}

#[derive(Clone, Copy)]
struct Acc {
    area: f64,
    arap: f64,
    conformal: f64,
    ad: f64,
    ad_area: f64,
    mips: f64,
    amips: f64,
    symdir: f64,
    barrier_ok: bool,
    max_s1: f64,
    min_s2: f64,
    nondegenerate: usize,
    flipped: usize,
    degenerate: usize,
    uv_area: f64,
    area_3d: f64,
}

impl Acc {
    fn new() -> Acc {
        Acc {
            area: 0.0,
            arap: 0.0,
            conformal: 0.0,
            ad: 0.0,
            ad_area: 0.0,
            mips: 0.0,
            amips: 0.0,
            symdir: 0.0,
            barrier_ok: true,
            max_s1: f64::NEG_INFINITY,
            min_s2: f64::INFINITY,
            nondegenerate: 0,
            flipped: 0,
            degenerate: 0,
            uv_area: 0.0,
            area_3d: 0.0,
        }
    }

    fn add(&mut self, r: &TriEval) {
        self.area_3d += r.area_3d;
        self.uv_area += r.uv_area;
        self.flipped += r.flipped as usize;
        if r.degenerate {
            self.degenerate += 1;
            return;
        }
        let [s1, s2] = r.s;
        let w = r.area_3d;
        self.nondegenerate += 1;
        self.area += w;
        self.arap += w * Energy::Arap.of(s1, s2);
        self.conformal += w * Energy::Conformal.of(s1, s2);
        let j = Energy::Area.of(s1, s2);
        if !r.flipped && j > 0.0 {
            self.ad += w * j.ln().abs();
            self.ad_area += w;
        }
        if r.flipped || s2.is_nan() || s2 <= 0.0 {
            self.barrier_ok = false;
        } else {
            self.mips += w * Energy::Mips.of(s1, s2);
            self.amips += w * Energy::Amips.of(s1, s2);
            self.symdir += w * Energy::SymmetricDirichlet.of(s1, s2);
        }
        self.max_s1 = self.max_s1.max(s1);
        self.min_s2 = self.min_s2.min(s2);
    }

    fn merge(&mut self, o: &Acc) {
        self.area += o.area;
        self.arap += o.arap;
        self.conformal += o.conformal;
        self.ad += o.ad;
        self.ad_area += o.ad_area;
        self.mips += o.mips;
        self.amips += o.amips;
        self.symdir += o.symdir;
        self.barrier_ok &= o.barrier_ok;
        self.max_s1 = self.max_s1.max(o.max_s1);
        self.min_s2 = self.min_s2.min(o.min_s2);
        self.nondegenerate += o.nondegenerate;
        self.flipped += o.flipped;
        self.degenerate += o.degenerate;
        self.uv_area += o.uv_area;
        self.area_3d += o.area_3d;
    }
}

/// `min_c Σ w |x − c| / Σ w` over `(x, w)` samples (`x = ln(s1 s2)`, `w` the 3D area): the
/// mean log-area distortion after the best uniform scaling, attained at the weighted median of
/// `x` (0 with no weight). Sorts `samples`.
pub fn best_scale_log_area(samples: &mut [(f64, f64)]) -> f64 {
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = samples.iter().map(|s| s.1).sum();
    if total <= 0.0 {
        return 0.0;
    }
    let mut acc = 0.0;
    let c = samples
        .iter()
        .find(|s| {
            acc += s.1;
            acc >= 0.5 * total
        })
        .map_or(0.0, |s| s.0);
    samples.iter().map(|s| s.1 * (s.0 - c).abs()).sum::<f64>() / total
}

/// All distortion measures of `uv` on `mesh` ([`Metrics`]); `topo` must be built from `mesh`.
///
/// The barrier energies (MIPS, AMIPS, symmetric Dirichlet) are `None` when any non-degenerate
/// triangle is flipped or has `s2 = 0` (they are infinite there), or when the mean overflows.
pub fn metrics(mesh: &Mesh, topo: &Topology, frames: &Frames, uv: &[[f64; 2]]) -> Metrics {
    let nt = mesh.triangles.len();
    let partials: Vec<(Acc, Vec<(f64, f64)>)> = (0..nt.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut a = Acc::new();
            let mut log_area = Vec::new();
            for t in c * CHUNK..nt.min((c + 1) * CHUNK) {
                let r = eval_triangle(mesh, frames, uv, t);
                a.add(&r);
                let j = Energy::Area.of(r.s[0], r.s[1]);
                if !r.degenerate && !r.flipped && j > 0.0 {
                    log_area.push((j.ln(), r.area_3d));
                }
            }
            (a, log_area)
        })
        .collect();
    let mut acc = Acc::new();
    let mut log_area = Vec::with_capacity(nt);
    for (p, l) in &partials {
        acc.merge(p);
        log_area.extend_from_slice(l);
    }
    let have = acc.nondegenerate > 0 && acc.area > 0.0;
    let mean = |x: f64| if have { x / acc.area } else { 0.0 };
    let barrier = |x: f64| {
        if have && acc.barrier_ok {
            let v = x / acc.area;
            v.is_finite().then_some(v)
        } else {
            None
        }
    };
    Metrics {
        arap_energy: mean(acc.arap),
        conformal: mean(acc.conformal),
        area_distortion: if acc.ad_area > 0.0 {
            acc.ad / acc.ad_area
        } else {
            0.0
        },
        area_distortion_best_scale: best_scale_log_area(&mut log_area),
        mips: barrier(acc.mips),
        amips: barrier(acc.amips),
        symmetric_dirichlet: barrier(acc.symdir),
        max_sigma: if acc.nondegenerate > 0 {
            acc.max_s1
        } else {
            0.0
        },
        min_singular: if acc.nondegenerate > 0 {
            acc.min_s2
        } else {
            0.0
        },
        flipped: acc.flipped,
        degenerate: acc.degenerate,
        triangles: nt,
        uv_area: acc.uv_area,
        area_3d: acc.area_3d,
        local_injectivity: local_injectivity(topo, uv),
        boundary_crossings: boundary_crossings(&boundary_edges(topo), uv),
    }
}

#[cfg(test)]
mod tests {
    use super::super::svd2::rot;
    use super::super::testutil::{Rng, diff, frob, grid, xy};
    use super::super::*;
    use super::*;
    use std::f64::consts::E;
    const IDENTITY: [[f64; 2]; 2] = [[1.0, 0.0], [0.0, 1.0]];

    fn all_metrics(mesh: &Mesh, uv: &[[f64; 2]]) -> Metrics {
        metrics(mesh, &Topology::new(mesh), &Frames::new(mesh), uv)
    }

    #[test]
    fn jacobian_recovers_affine_maps() {
        let mut rng = Rng(5);
        for _ in 0..1000 {
            let p: Vec<[f64; 3]> = (0..3).map(|_| [rng.s(), rng.s(), rng.s()]).collect();
            let mesh = Mesh::from_triangles(p, vec![[0, 1, 2]]).unwrap();
            let fr = Frames::new(&mesh);
            let c = fr.corners(0);
            let j = jacobian(&fr, 0, c).unwrap();
            assert!(
                frob(diff(j, IDENTITY)) < 1e-12,
                "frame corners map by the identity: {j:?}"
            );
            let a = [[rng.s(), rng.s()], [rng.s(), rng.s()]];
            let tr = [rng.s(), rng.s()];
            let uv = c.map(|x| {
                [
                    a[0][0] * x[0] + a[0][1] * x[1] + tr[0],
                    a[1][0] * x[0] + a[1][1] * x[1] + tr[1],
                ]
            });
            let j = jacobian(&fr, 0, uv).unwrap();
            let area = fr.area[0];
            let l2 = (fr.e1[0][0])
                .powi(2)
                .max(fr.e2[0][0].powi(2) + fr.e2[0][1].powi(2));
            assert!(
                frob(diff(j, a)) <= 1e-13 * l2 / area * (1.0 + frob(a)),
                "{j:?} vs {a:?}"
            );
        }
        let fr = Frames::new(
            &Mesh::from_triangles(
                vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
                vec![[0, 1, 2]],
            )
            .unwrap(),
        );
        assert_eq!(jacobian(&fr, 0, [[0.0; 2]; 3]), None);
        assert_eq!(jacobian(&fr, 7, [[0.0; 2]; 3]), None);
    }

    #[test]
    fn energies_of_identity_scale_and_mirror() {
        let mut rng = Rng(6);
        let mesh = grid(6, 0.3, &mut rng);
        let uv = xy(&mesh);
        let tol = 1e-12;
        let m = all_metrics(&mesh, &uv);
        assert!(
            m.arap_energy.abs() < tol && m.conformal.abs() < tol && m.area_distortion.abs() < tol,
            "{m:?}"
        );
        assert!((m.mips.unwrap() - 2.0).abs() < tol);
        assert!((m.symmetric_dirichlet.unwrap() - 4.0).abs() < tol);
        assert!(
            (m.amips.unwrap() - E).abs() < tol,
            "amips at identity = e^(1/2·1 + 1/2·1) = e"
        );
        assert!((m.max_sigma - 1.0).abs() < tol && (m.min_singular - 1.0).abs() < tol);
        assert_eq!((m.flipped, m.degenerate, m.triangles), (0, 0, 72));
        assert!((m.uv_area - 36.0).abs() < 1e-12 && (m.area_3d - 36.0).abs() < 1e-12);
        assert_eq!(
            m.local_injectivity,
            LocalInjectivity {
                bad_interior: 0,
                bad_boundary: 0,
                first_bad_vertex: None
            }
        );
        assert_eq!(m.boundary_crossings, 0);
        // Rotated and translated: still an isometry.
        let r = rot(0.7);
        let uvr: Vec<[f64; 2]> = uv
            .iter()
            .map(|p| {
                [
                    r[0][0] * p[0] + r[0][1] * p[1] + 3.0,
                    r[1][0] * p[0] + r[1][1] * p[1] - 1.0,
                ]
            })
            .collect();
        let m = all_metrics(&mesh, &uvr);
        assert!(m.arap_energy.abs() < tol && (m.symmetric_dirichlet.unwrap() - 4.0).abs() < tol);

        let uv2: Vec<[f64; 2]> = uv.iter().map(|p| [2.0 * p[0], 2.0 * p[1]]).collect();
        let m = all_metrics(&mesh, &uv2);
        assert!(
            (m.arap_energy - 2.0).abs() < tol && m.conformal.abs() < tol,
            "{m:?}"
        );
        assert!((m.area_distortion - 4f64.ln()).abs() < tol);
        // A uniform scale is no distortion at the best scale.
        assert!(m.area_distortion_best_scale.abs() < tol);
        assert!((m.mips.unwrap() - 2.0).abs() < tol);
        assert!((m.symmetric_dirichlet.unwrap() - (8.0 + 0.5)).abs() < tol);
        let amips2 = (0.5f64 + 0.25 * (4.0 + 0.25)).exp();
        assert!((m.amips.unwrap() - amips2).abs() < tol * amips2);
        assert!((m.uv_area - 144.0).abs() < 1e-10);

        // Anisotropic stretch diag(3, 1): conformal = (3 − 1)²/2 = 2, arap = 4.
        let uv3: Vec<[f64; 2]> = uv.iter().map(|p| [3.0 * p[0], p[1]]).collect();
        let m = all_metrics(&mesh, &uv3);
        assert!(
            (m.conformal - 2.0).abs() < tol && (m.arap_energy - 4.0).abs() < tol,
            "{m:?}"
        );
        assert!((m.mips.unwrap() - (3.0 + 1.0 / 3.0)).abs() < tol);

        let mirror: Vec<[f64; 2]> = uv.iter().map(|p| [p[0], -p[1]]).collect();
        let m = all_metrics(&mesh, &mirror);
        assert_eq!(m.flipped, 72);
        assert_eq!((m.mips, m.amips, m.symmetric_dirichlet), (None, None, None));
        assert!((m.min_singular + 1.0).abs() < tol && (m.max_sigma - 1.0).abs() < tol);
        assert!((m.conformal - 2.0).abs() < tol && (m.arap_energy - 4.0).abs() < tol);
        assert_eq!(m.area_distortion, 0.0);
        assert!((m.uv_area + 36.0).abs() < 1e-12);
        // Every interior vertex winds −1 times; boundary sums are negative.
        assert_eq!(m.local_injectivity.bad_interior, 25);
        assert_eq!(m.local_injectivity.bad_boundary, 24);
        assert_eq!(m.local_injectivity.first_bad_vertex, Some(0));
        assert_eq!(m.boundary_crossings, 0);
        let d = triangle_distortion(&mesh, &Frames::new(&mesh), &mirror);
        assert!(
            d.flipped.iter().all(|&f| f)
                && d.s.iter().all(|s| s[1] < 0.0)
                && !d.degenerate.iter().any(|&x| x)
        );

        // One flipped triangle: the barrier energies go, the others stay.
        let mut one = uv.clone();
        one[7 + 7] = [2.5, 2.5]; // vertex (1, 2) pulled across its neighbours
        let m = all_metrics(&mesh, &one);
        assert!(m.flipped > 0 && m.mips.is_none() && m.arap_energy.is_finite());
        assert!(m.local_injectivity.bad_interior + m.local_injectivity.bad_boundary > 0);
    }

    fn assert_finite(m: &Metrics) {
        let f = [
            m.arap_energy,
            m.conformal,
            m.area_distortion,
            m.max_sigma,
            m.min_singular,
            m.uv_area,
            m.area_3d,
        ];
        assert!(f.iter().all(|x| x.is_finite()), "{m:?}");
        for x in [m.mips, m.amips, m.symmetric_dirichlet]
            .into_iter()
            .flatten()
        {
            assert!(x.is_finite(), "{m:?}");
        }
        let json = serde_json::to_string(m).unwrap();
        assert!(!json.contains("NaN") && !json.contains("inf"), "{json}");
    }

    #[test]
    fn degenerate_input_is_nan_free() {
        // Degenerate 3D triangles: collinear, repeated positions, a point.
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [5.0, 5.0, 5.0],
            [1.0, 1.0, 0.0],
        ];
        let t = vec![[0, 1, 2], [0, 3, 4], [5, 5, 5], [0, 1, 6], [0, 6, 3]];
        let mesh = Mesh::from_triangles(p, t).unwrap();
        let uv_sets: Vec<Vec<[f64; 2]>> = vec![
            xy(&mesh),
            vec![[0.0, 0.0]; 7], // coincident UVs
            vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [2.0, 0.0],
                [3.0, 0.0],
                [4.0, 0.0],
                [5.0, 0.0],
                [6.0, 0.0],
            ], // zero-area UV
            vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [0.0, 0.0],
                [0.0, 1.0],
                [0.0, 1.0],
                [1.0, 1.0],
                [1.0, 0.0],
            ], // UV 0-area & coincident
            vec![
                [0.0, 0.0],
                [1e-300, 0.0],
                [0.0, 0.0],
                [0.0, 1e-300],
                [0.0, 1.0],
                [1.0, 1.0],
                [1e-300, 1e-300],
            ],
        ];
        for uv in &uv_sets {
            let m = all_metrics(&mesh, uv);
            assert_finite(&m);
            assert_eq!(m.degenerate, 3, "{m:?}");
            let d = triangle_distortion(&mesh, &Frames::new(&mesh), uv);
            assert!(d.s.iter().all(|s| s[0].is_finite() && s[1].is_finite()));
            assert_eq!(d.degenerate, vec![true, true, true, false, false]);
        }
        // Only degenerate triangles.
        let mesh = Mesh::from_triangles(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let m = all_metrics(&mesh, &[[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert_finite(&m);
        assert_eq!((m.degenerate, m.flipped, m.mips), (1, 0, None));
        let m = all_metrics(&mesh, &[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]);
        assert_eq!(
            m.flipped, 1,
            "flipped is the UV orientation, degenerate or not"
        );
        // Nearly degenerate 3D triangle and a collapsed UV triangle.
        let mesh = Mesh::from_triangles(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.5, 1e-14, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        for uv in [
            vec![[0.0, 0.0], [1.0, 0.0], [0.5, 1e-14]],
            vec![[0.0, 0.0], [1.0, 0.0], [0.5, 0.0]],
            vec![[0.0, 0.0]; 3],
        ] {
            assert_finite(&all_metrics(&mesh, &uv));
        }
        // Too few UVs / NaN UVs: no panic.
        let mesh = grid(2, 0.0, &mut Rng(1));
        let _ = all_metrics(&mesh, &[[0.0, 0.0]]);
        let mut uv = xy(&mesh);
        uv[4] = [f64::NAN, 0.0];
        let m = all_metrics(&mesh, &uv);
        // The centre and the 6 vertices sharing a triangle with it (all but two corners) are bad.
        assert_eq!(
            m.local_injectivity.bad_interior + m.local_injectivity.bad_boundary,
            7
        );
        assert!(serde_json::to_string(&m).is_ok());
    }

    #[test]
    fn results_do_not_depend_on_thread_count() {
        let mut rng = Rng(7);
        let mesh = grid(80, 0.45, &mut rng); // 12800 triangles: several chunks
        let uv: Vec<[f64; 2]> = xy(&mesh)
            .iter()
            .map(|p| [p[0] + 0.8 * rng.s(), p[1] * 1.3 + 0.8 * rng.s()])
            .collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let m = all_metrics(&mesh, &uv);
                let d = triangle_distortion(&mesh, &Frames::new(&mesh), &uv);
                (serde_json::to_string(&m).unwrap(), d)
            })
        };
        let (a, da) = run(1);
        let (b, db) = run(2);
        let (c, dc) = run(5);
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert!(da == db && da == dc);
        assert!(
            a.contains("\"flipped\":") && !a.contains("\"flipped\":0,"),
            "{a}"
        );
    }

    #[test]
    fn best_scale_log_area_is_the_deviation_from_the_weighted_median() {
        // Weights 1, 2, 1 at ln 2, ln 4, ln 8: the median ln 4, deviations ln 2 twice, so
        // (ln 2 + ln 2) / 4.
        let mut s = vec![(8f64.ln(), 1.0), (2f64.ln(), 1.0), (4f64.ln(), 2.0)];
        let d = best_scale_log_area(&mut s);
        assert!((d - 0.5 * 2f64.ln()).abs() < 1e-15, "{d}");
        // Shifting every sample (rescaling the map) changes nothing.
        let mut t: Vec<(f64, f64)> = s.iter().map(|&(x, w)| (x + 3.0, w)).collect();
        assert!((best_scale_log_area(&mut t) - d).abs() < 1e-15);
        assert_eq!(best_scale_log_area(&mut []), 0.0);
    }
}
