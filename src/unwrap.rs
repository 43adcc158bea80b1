//! One-shot unwrapping: validate, split into connected components, run the chosen method on
//! each ([`crate::methods::registry`]), lay the components out side by side. With
//! [`CutMode::Auto`] every component is first cut to a disk ([`crate::mesh::cut`]), after a
//! mesh with non-manifold edges is repaired ([`crate::mesh::repair`]).
//!
//! Imports `mesh`, `methods`, `geometry`, `limits` and `error`; only the CLI, `report` and `param` import
//! it.

use std::time::Instant;

use crate::error::{Error, MeshError, MeshErrorKind, Result};
use crate::geometry::Prepared;
use crate::limits::Job;
use crate::mesh::repair::{RepairOptions, RepairReport, repair};
use crate::mesh::validate::{Validation, validate};
use crate::mesh::{Mesh, Topology};
use crate::methods::iterative::Stop;
use crate::methods::registry;
use crate::methods::spec::{Ctx, Detail};
use crate::methods::tutte::TutteWeights;

pub use crate::methods::arap::ArapOptions;
pub use crate::methods::options::{
    Backend, Boundary, CutMode, Init, Method, SlimOptions, UnwrapOptions,
};
pub use crate::methods::spec::{Progress, Timings};

/// Per-component outcome.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ComponentResult {
    pub vertices: usize,
    pub triangles: usize,
    pub boundary_loops: usize,
    /// Iterations run (ARAP, SLIM; 0 for direct methods).
    pub iterations: usize,
    /// The iterative method's energy after each iteration, starting with the start map's:
    /// ARAP's for ARAP, the symmetric Dirichlet energy for SLIM.
    pub energies: Vec<f64>,
    /// SLIM's start: the Tutte weights of the flip-free start map (cotangent, else uniform).
    pub start_weights: Option<TutteWeights>,
    /// ABF++ / linear ABF: the largest triangle, vertex or wheel constraint residual of the
    /// angles (radians).
    pub constraint_residual: Option<f64>,
    /// SCP: the eigenvalue `λ` and the generalised eigen-residual reached.
    pub eigenvalue: Option<f64>,
    pub eigen_residual: Option<f64>,
    pub stop: Option<Stop>,
    /// LSCM pins used (global vertex indices), for LSCM and an LSCM start.
    pub pins: Option<(u32, u32)>,
    /// Cotangent weights clamped in this component.
    pub clamped_triangles: usize,
    /// GPU ARAP: each global step's CG iterations and counters (dispatches, submits,
    /// readbacks, bytes); absent on the CPU.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub global_steps: Vec<crate::backend::SolveInfo>,
    /// GPU ARAP: bytes one CG iteration moves, by kernel (from the array sizes).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bytes_per_kernel: Vec<crate::backend::KernelBytes>,
    /// Set when the requested method failed on this component and a nearer one ran instead
    /// ([`crate::methods::MethodSpec::fallback`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<MethodFallback>,
    /// Set when the method's map had flipped triangles and they were repaired
    /// ([`crate::methods::untangle`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flip_repair: Option<crate::methods::untangle::Untangled>,
    /// ARAP with `--injective`: the ARAP map's flips and crossings and whether the barrier
    /// iteration ran ([`crate::methods::bijective`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub injective: Option<crate::methods::bijective::InjectiveReport>,
    /// The orbifold method: cones, cut segments and their transitions, flips, seam mismatch
    /// (vertex indices are the input's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orbifold: Option<crate::methods::spec::OrbifoldReport>,
}

/// The method that ran instead of the requested one, and why.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct MethodFallback {
    /// The method whose map this component has (a `--method` name).
    pub method: String,
    /// The failure of each method tried before it, in order.
    pub reason: String,
}

/// The result of [`unwrap()`].
#[derive(Debug, Clone)]
pub struct UnwrapResult {
    /// One UV per UV vertex: the input's vertices (unreferenced ones get (0, 0)), then, after a
    /// cut, the extra copies of seam vertices.
    pub uv: Vec<[f64; 2]>,
    /// Input vertex of each UV vertex (the identity without a cut).
    pub xref: Vec<u32>,
    /// After a cut: the UV vertex of every input polygon corner (in `face_vertices` order).
    pub corner_uv: Option<Vec<u32>>,
    /// After a cut: the mesh the UVs belong to (the input's triangles over the UV vertices).
    pub cut_mesh: Option<Mesh>,
    pub components: Vec<ComponentResult>,
    pub validation: Validation,
    /// With [`CutMode::Auto`]: what [`crate::mesh::repair`] changed (non-manifold edges).
    pub repair: RepairReport,
    pub timings: Timings,
    /// Name of the backend that ran.
    pub backend: String,
    /// Set when `auto` fell back to the CPU, with the reason.
    pub fallback: Option<String>,
}

impl UnwrapResult {
    /// The most iterations any component ran.
    pub fn iterations(&self) -> usize {
        self.components
            .iter()
            .map(|c| c.iterations)
            .max()
            .unwrap_or(0)
    }

    /// Area-weighted ARAP energy over components after each iteration (components that stopped
    /// early keep their last value).
    pub fn energies(&self, areas: &[f64]) -> Vec<f64> {
        let n = self
            .components
            .iter()
            .map(|c| c.energies.len())
            .max()
            .unwrap_or(0);
        let total: f64 = areas.iter().sum();
        (0..n)
            .map(|k| {
                self.components
                    .iter()
                    .zip(areas)
                    .map(|(c, a)| {
                        c.energies
                            .get(k)
                            .or(c.energies.last())
                            .copied()
                            .unwrap_or(0.0)
                            * a
                    })
                    .sum::<f64>()
                    / if total > 0.0 { total } else { 1.0 }
            })
            .collect()
    }
}

/// A component as a mesh of its own, with the map back to input vertex indices.
pub struct Submesh {
    pub mesh: Mesh,
    /// Input vertex of each submesh vertex.
    pub xref: Vec<u32>,
}

/// Splits the mesh's triangles by component (as numbered in `topo`).
pub fn split_components(mesh: &Mesh, topo: &Topology) -> Result<Vec<Submesh>> {
    let nc = topo.components.len();
    let mut local = vec![u32::MAX; mesh.num_vertices()];
    let mut tris: Vec<Vec<[u32; 3]>> = vec![Vec::new(); nc];
    let mut faces: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let c = topo.tri_component[t] as usize;
        tris[c].push(*tri);
        faces[c].push(mesh.tri_face[t]);
    }
    let mut out = Vec::with_capacity(nc);
    for c in 0..nc {
        let mut xref = Vec::new();
        let mut positions = Vec::new();
        let tri: Vec<[u32; 3]> = tris[c]
            .iter()
            .map(|t| {
                t.map(|v| {
                    if local[v as usize] == u32::MAX {
                        local[v as usize] = xref.len() as u32;
                        xref.push(v);
                        positions.push(mesh.positions[v as usize]);
                    }
                    local[v as usize]
                })
            })
            .collect();
        for &v in &xref {
            local[v as usize] = u32::MAX;
        }
        let mut m = Mesh::from_triangles(positions, tri)?;
        m.source = mesh.source.clone();
        // Keep error locations in terms of the input faces and lines.
        m.face_line = faces[c]
            .iter()
            .map(|&f| mesh.face_line.get(f as usize).copied().unwrap_or(0))
            .collect();
        m.vertex_line = xref
            .iter()
            .map(|&v| mesh.vertex_line.get(v as usize).copied().unwrap_or(0))
            .collect();
        out.push(Submesh { mesh: m, xref });
    }
    Ok(out)
}

/// Unwraps every component of `mesh` with `opts`; `progress` may cancel by returning `false`.
pub fn unwrap(
    mesh: &Mesh,
    opts: &UnwrapOptions,
    progress: &mut dyn FnMut(&Progress) -> bool,
) -> Result<UnwrapResult> {
    (opts.limits).check_job(mesh.source.as_deref(), Job::Param, mesh.num_faces() as u64)?;
    let spec = registry::spec(opts.method)?;
    let needs = spec.needs(opts);
    // A method that cuts closed components itself ignores `--cut`; one that maps disks too
    // cuts closed meshes itself only when no `--cut` is asked for.
    if needs.closed || (needs.closed_too && opts.cut == CutMode::None && all_closed(mesh)) {
        return unwrap_closed(mesh, opts, progress);
    }
    if opts.cut == CutMode::Auto {
        return unwrap_cut(mesh, opts, progress);
    }
    let t0 = Instant::now();
    let topo = Topology::new(mesh);
    let validation = validate(mesh, &topo)?;
    // Method requirements, checked on the input so errors name input faces.
    for (ci, comp) in topo.components.iter().enumerate() {
        let first = topo
            .tri_component
            .iter()
            .position(|&c| c as usize == ci)
            .unwrap_or(0);
        if comp.boundary_loops.is_empty() {
            return Err(mesh.error_at_triangle(MeshErrorKind::Closed, first).into());
        }
        if comp.genus >= 0.5 {
            return Err(mesh
                .error_at_triangle(
                    MeshErrorKind::HigherGenus {
                        genus: comp.genus.round() as usize,
                    },
                    first,
                )
                .into());
        }
        if needs.one_boundary_loop && comp.boundary_loops.len() > 1 {
            return Err(mesh
                .error_at_triangle(
                    MeshErrorKind::SeveralBoundaryLoops {
                        loops: comp.boundary_loops.len(),
                    },
                    first,
                )
                .into());
        }
    }
    if needs.cpu_only && opts.backend == Backend::Gpu {
        return Err(Error::Invalid(format!(
            "{} runs on the CPU only (no GPU path yet): use --backend cpu or auto",
            spec.label()
        )));
    }
    let subs = split_components(mesh, &topo)?;
    let mut timings = Timings {
        prepare: t0.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let mut uv = vec![[0.0; 2]; mesh.num_vertices()];
    let mut results = Vec::with_capacity(subs.len());
    let mut placed: Vec<Vec<[f64; 2]>> = Vec::with_capacity(subs.len());
    let nsub = subs.len();
    let mut backend = String::from("cpu");
    let mut fallback = None;
    for (ci, sub) in subs.into_iter().enumerate() {
        let xref = sub.xref;
        let clock = Instant::now();
        let p = Prepared::new(sub.mesh);
        let local = |v: u32| xref.iter().position(|&x| x == v).map(|l| l as u32);
        let pins = match opts.pins {
            Some((a, b)) => match (local(a), local(b)) {
                (Some(la), Some(lb)) => Some((la, lb)),
                (None, None) => None,
                _ => {
                    return Err(Error::Invalid(format!(
                        "pins {a} and {b} lie in different components"
                    )));
                }
            },
            None => None,
        };
        let corners: Vec<u32> = opts
            .orbifold
            .corners
            .iter()
            .filter_map(|&c| local(c))
            .collect();
        if !corners.is_empty() && corners.len() != opts.orbifold.corners.len() {
            return Err(Error::Invalid(format!(
                "the BFF corners {:?} lie in different components",
                opts.orbifold.corners
            )));
        }
        let mut ctx = Ctx {
            opts,
            pins,
            fixed_vertex: opts.arap.fixed_vertex.and_then(local),
            corners,
            component: ci,
            components: nsub,
            progress: &mut *progress,
            timings: &mut timings,
            clock,
        };
        // A method that cannot map this disk hands over to its nearest fallback, saying so.
        let mut chosen = spec;
        let mut failures: Vec<String> = Vec::new();
        let out = loop {
            match chosen.run(&p, &mut ctx) {
                Ok(o) => break o,
                // A solver's failure, or angles collapsing (ABF++ on sharp cones): not the
                // input's fault, so the next method may succeed.
                Err(
                    e @ (Error::Solver(_)
                    | Error::Mesh(MeshError {
                        kind: MeshErrorKind::AngleCollapse { .. },
                        ..
                    })),
                ) => {
                    let next = chosen.fallback().and_then(|m| registry::spec(m).ok());
                    match next {
                        Some(n) if failures.len() < 4 => {
                            failures.push(format!("{} failed: {e}", chosen.name()));
                            chosen = n;
                        }
                        _ => return Err(e),
                    }
                }
                Err(e) => return Err(e),
            }
        };
        let method_fallback = (!failures.is_empty()).then(|| MethodFallback {
            method: chosen.name().to_string(),
            reason: failures.join("; "),
        });
        if let Some(f) = &method_fallback {
            fallback.get_or_insert_with(|| {
                format!("component {ci}: {}; fell back to {}", f.reason, f.method)
            });
        }
        if let Some(b) = out.backend {
            backend = b;
        }
        if out.fallback.is_some() {
            fallback = out.fallback;
        }
        let mut res = ComponentResult {
            vertices: p.mesh.num_vertices(),
            triangles: p.mesh.num_triangles(),
            boundary_loops: p.topo.boundary_loops.len(),
            iterations: out.iterations,
            energies: out.energies,
            start_weights: None,
            constraint_residual: None,
            eigenvalue: None,
            eigen_residual: None,
            stop: out.stop,
            pins: None,
            clamped_triangles: p.cot.clamped,
            global_steps: out.global_steps,
            bytes_per_kernel: out.bytes_per_kernel,
            fallback: method_fallback,
            flip_repair: out.flip_repair,
            injective: out.injective,
            orbifold: None,
        };
        match out.detail {
            Detail::None => {}
            Detail::Pins((a, b)) => res.pins = Some((xref[a as usize], xref[b as usize])),
            Detail::StartWeights(w) => res.start_weights = Some(w),
            Detail::ConstraintResidual(r) => res.constraint_residual = Some(r),
            Detail::Eigen { value, residual } => {
                res.eigenvalue = Some(value);
                res.eigen_residual = Some(residual);
            }
        }
        placed.push(out.uv);
        results.push((res, xref));
    }
    let shifts = side_by_side(&placed);
    for ((u, (_, xref)), shift) in placed.iter().zip(&results).zip(&shifts) {
        for (l, &g) in xref.iter().enumerate() {
            uv[g as usize] = [u[l][0] + shift[0], u[l][1] + shift[1]];
        }
    }
    Ok(UnwrapResult {
        xref: (0..uv.len() as u32).collect(),
        uv,
        corner_uv: None,
        cut_mesh: None,
        components: results.into_iter().map(|(r, _)| r).collect(),
        validation,
        repair: RepairReport::default(),
        timings,
        backend,
        fallback,
    })
}

/// Whether every component of `mesh` is closed (no boundary edge; pinched or non-manifold
/// edges do not count as boundary, the repair pairs them).
fn all_closed(mesh: &Mesh) -> bool {
    let topo = Topology::new(mesh);
    topo.boundary_loops.is_empty() && !mesh.triangles.is_empty()
}

/// The shift of each component's UVs that lays them side by side along `u`, 5% of the
/// tallest apart, bottoms at 0 (a single component keeps its coordinates).
fn side_by_side(placed: &[Vec<[f64; 2]>]) -> Vec<[f64; 2]> {
    let gap_frac = 0.05;
    let mut cursor = 0.0;
    let multi = placed.len() > 1;
    let max_h = placed
        .iter()
        .map(|u| {
            let (lo, hi) = u
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x[1]), h.max(x[1]))
                });
            hi - lo
        })
        .fold(0.0, f64::max);
    let mut shifts = Vec::with_capacity(placed.len());
    for u in placed {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for x in u {
            for k in 0..2 {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        shifts.push(if multi {
            [cursor - lo[0], -lo[1]]
        } else {
            [0.0, 0.0]
        });
        cursor += (hi[0] - lo[0]) + gap_frac * max_h.max(hi[0] - lo[0]);
    }
    shifts
}

/// The component `sub` (vertex `i` is input vertex `xref[i]`, triangles the input's `tris`)
/// with the input's polygons over its vertices, so a method sees which edges are polygon
/// diagonals (`tri_face`); `sub` as it is where they do not triangulate back the same.
fn with_polygons(mesh: &Mesh, sub: Mesh, xref: &[u32], tris: &[usize]) -> Mesh {
    let mut local = std::collections::HashMap::with_capacity(xref.len());
    for (i, &v) in xref.iter().enumerate() {
        local.insert(v, i as u32);
    }
    let mut polygons: Vec<Vec<u32>> = Vec::new();
    let mut last = None;
    for &t in tris {
        let f = mesh.tri_face.get(t).copied();
        if f != last {
            last = f;
            let face = f.map_or(&[][..], |f| mesh.face(f as usize));
            polygons.push(face.iter().filter_map(|v| local.get(v).copied()).collect());
        }
    }
    match Mesh::from_polygons(sub.positions.clone(), &polygons) {
        Ok(mut m) if m.triangles == sub.triangles => {
            m.source = sub.source.clone();
            m.face_line = face_lines(mesh, tris, &m);
            m.vertex_line = sub.vertex_line.clone();
            m
        }
        _ => sub,
    }
}

/// The input line of each polygon of `m`, whose triangles are the input's `tris`.
fn face_lines(mesh: &Mesh, tris: &[usize], m: &Mesh) -> Vec<u32> {
    let mut lines = vec![0; m.num_faces()];
    for (lt, &t) in tris.iter().enumerate() {
        let f = mesh.tri_face[t] as usize;
        if let Some(&l) = mesh.face_line.get(f) {
            lines[m.tri_face[lt] as usize] = l;
        }
    }
    lines
}

/// [`unwrap()`] for a method that maps closed components whole and cuts them itself
/// ([`crate::methods::Needs::closed`]): every component must be a closed surface of genus 0
/// or 1
/// (after non-manifold edges are repaired); the method's cuts are joined into one cut mesh
/// (the input's vertices keep their index for their first copy, the other copies appended)
/// and the components laid out side by side.
fn unwrap_closed(
    mesh: &Mesh,
    opts: &UnwrapOptions,
    progress: &mut dyn FnMut(&Progress) -> bool,
) -> Result<UnwrapResult> {
    let spec = registry::spec(opts.method)?;
    let t0 = Instant::now();
    let topo = Topology::new(mesh);
    // Non-manifold edges and vertices are repaired first (vertices split into one per fan).
    if !topo.non_manifold_edges.is_empty() || !topo.non_manifold_vertices.is_empty() {
        let rep = repair(mesh, &topo, &RepairOptions::default());
        if let Some(e) = crate::mesh::validate::non_manifold_edge(&rep.mesh, &rep.topo) {
            return Err(e.into());
        }
        if !rep.topo.non_manifold_vertices.is_empty() {
            return validate(mesh, &topo).and(Err(Error::Invalid(
                "repair left non-manifold vertices".into(),
            )));
        }
        drop(topo);
        let back = |v: u32| rep.xref.get(v as usize).copied().unwrap_or(v);
        let mut res = unwrap_closed(&rep.mesh, opts, progress).map_err(|e| match e {
            Error::Mesh(mut m) => {
                m.vertex = m.vertex.map(|v| back(v as u32) as usize);
                Error::Mesh(m)
            }
            e => e,
        })?;
        for x in &mut res.xref {
            *x = back(*x);
        }
        for c in &mut res.components {
            if let Some(o) = &mut c.orbifold {
                o.map_vertices(back);
            }
        }
        res.repair = rep.report;
        return Ok(res);
    }
    let validation = validate(mesh, &topo)?;
    for (ci, comp) in topo.components.iter().enumerate() {
        if !comp.boundary_loops.is_empty() || !(comp.genus == 0.0 || comp.genus == 1.0) {
            let first = topo
                .tri_component
                .iter()
                .position(|&c| c as usize == ci)
                .unwrap_or(0);
            let kind = MeshErrorKind::NotSphere {
                loops: comp.boundary_loops.len(),
                euler: comp.euler,
            };
            return Err(mesh.error_at_triangle(kind, first).into());
        }
    }
    if spec.needs(opts).cpu_only && opts.backend == Backend::Gpu {
        return Err(Error::Invalid(format!(
            "{} runs on the CPU only (no GPU path yet): use --backend cpu or auto",
            spec.label()
        )));
    }
    let subs = split_components(mesh, &topo)?;
    // Input triangle of each component's triangles (split_components keeps input order).
    let mut tri_of: Vec<Vec<usize>> = vec![Vec::new(); subs.len()];
    for (t, &c) in topo.tri_component.iter().enumerate() {
        tri_of[c as usize].push(t);
    }
    let mut timings = Timings {
        prepare: t0.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let n = mesh.num_vertices();
    let mut xref: Vec<u32> = (0..n as u32).collect();
    let mut triangles = vec![[0u32; 3]; mesh.num_triangles()];
    let mut placed = Vec::with_capacity(subs.len());
    let mut ids: Vec<Vec<u32>> = Vec::with_capacity(subs.len());
    let mut results = Vec::with_capacity(subs.len());
    let nsub = subs.len();
    // Given cones name input vertices: they go to the component holding all of them (in its
    // own indices); the other components place their own.
    let given = &opts.orbifold.cones;
    let holder = |sub: &Submesh| {
        let local: Vec<Option<u32>> = given
            .iter()
            .map(|&c| sub.xref.iter().position(|&x| x == c).map(|l| l as u32))
            .collect();
        match local.iter().filter(|l| l.is_some()).count() {
            0 => Ok(None),
            k if k == local.len() => Ok(Some(local.into_iter().flatten().collect::<Vec<u32>>())),
            _ => Err(Error::Invalid(format!(
                "the cones {given:?} lie in different components"
            ))),
        }
    };
    let mut placed_given = given.is_empty();
    for (ci, sub) in subs.into_iter().enumerate() {
        let mut own = opts.clone();
        own.orbifold.cones = match holder(&sub)? {
            Some(local) => {
                placed_given = true;
                local
            }
            None => Vec::new(),
        };
        let p = Prepared::new(with_polygons(mesh, sub.mesh, &sub.xref, &tri_of[ci]));
        let mut ctx = Ctx {
            opts: &own,
            pins: None,
            fixed_vertex: None,
            corners: Vec::new(),
            component: ci,
            components: nsub,
            progress: &mut *progress,
            timings: &mut timings,
            clock: Instant::now(),
        };
        let out = spec.run(&p, &mut ctx)?;
        let cut = out
            .cut
            .ok_or_else(|| Error::Invalid(format!("{} returned no cut", spec.label())))?;
        let sn = p.mesh.num_vertices();
        // Global UV vertex of each cut vertex: a first copy keeps its input index.
        let id: Vec<u32> = cut
            .xref
            .iter()
            .enumerate()
            .map(|(c, &v)| {
                if c < sn {
                    sub.xref[c]
                } else {
                    xref.push(sub.xref[v as usize]);
                    (xref.len() - 1) as u32
                }
            })
            .collect();
        for (lt, &t) in tri_of[ci].iter().enumerate() {
            triangles[t] = cut.triangles[lt].map(|c| id[c as usize]);
        }
        let mut orbifold = out.orbifold;
        if let Some(o) = &mut orbifold {
            o.map_vertices(|v| sub.xref[v as usize]);
        }
        results.push(ComponentResult {
            vertices: cut.xref.len(),
            triangles: p.mesh.num_triangles(),
            boundary_loops: 0,
            iterations: out.iterations,
            energies: out.energies,
            start_weights: None,
            constraint_residual: None,
            eigenvalue: None,
            eigen_residual: None,
            stop: out.stop,
            pins: None,
            clamped_triangles: p.cot.clamped,
            global_steps: Vec::new(),
            bytes_per_kernel: Vec::new(),
            fallback: None,
            flip_repair: None,
            injective: None,
            orbifold,
        });
        placed.push(out.uv);
        ids.push(id);
    }
    if !placed_given {
        return Err(Error::Invalid(format!(
            "the cones {given:?} are not all vertices of the mesh's faces"
        )));
    }
    let mut uv = vec![[0.0; 2]; xref.len()];
    for ((u, id), shift) in placed.iter().zip(&ids).zip(side_by_side(&placed)) {
        for (c, &g) in id.iter().enumerate() {
            uv[g as usize] = [u[c][0] + shift[0], u[c][1] + shift[1]];
        }
    }
    let mut cm = Mesh::from_triangles(
        xref.iter().map(|&v| mesh.positions[v as usize]).collect(),
        triangles.clone(),
    )?;
    cm.source = mesh.source.clone();
    cm.face_line = mesh
        .tri_face
        .iter()
        .map(|&f| mesh.face_line.get(f as usize).copied().unwrap_or(0))
        .collect();
    cm.vertex_line = xref
        .iter()
        .map(|&v| mesh.vertex_line.get(v as usize).copied().unwrap_or(0))
        .collect();
    let mut corner = mesh.polygon_corners(&triangles);
    for (j, c) in corner.iter_mut().enumerate() {
        if *c == u32::MAX {
            *c = mesh.face_vertices[j];
        }
    }
    Ok(UnwrapResult {
        uv,
        xref,
        corner_uv: Some(corner),
        cut_mesh: Some(cm),
        components: results,
        validation,
        repair: RepairReport::default(),
        timings,
        backend: "cpu".into(),
        fallback: None,
    })
}

/// [`unwrap()`] after cutting every component to a disk.
fn unwrap_cut(
    mesh: &Mesh,
    opts: &UnwrapOptions,
    progress: &mut dyn FnMut(&Progress) -> bool,
) -> Result<UnwrapResult> {
    let t0 = Instant::now();
    let topo = Topology::new(mesh);
    // Non-manifold edges are repaired first: the cut and the method run on the working mesh,
    // whose UV vertices map back to the input through both `xref`s.
    if !topo.non_manifold_edges.is_empty() {
        let rep = repair(mesh, &topo, &RepairOptions::default());
        drop(topo);
        if let Some(e) = crate::mesh::validate::non_manifold_edge(&rep.mesh, &rep.topo) {
            return Err(e.into());
        }
        let back = |v: usize| rep.xref.get(v).map_or(v, |&x| x as usize);
        let mut res = unwrap_cut(&rep.mesh, opts, progress).map_err(|e| match e {
            Error::Mesh(mut m) => {
                m.vertex = m.vertex.map(back);
                Error::Mesh(m)
            }
            e => e,
        })?;
        for x in &mut res.xref {
            *x = back(*x as usize) as u32;
        }
        res.repair = rep.report;
        return Ok(res);
    }
    // The defects a cut cannot mend are reported on the input.
    let validation = match validate(mesh, &topo) {
        Ok(v) => v,
        Err(Error::Mesh(e))
            if matches!(
                e.kind,
                MeshErrorKind::NonManifoldVertex { .. }
                    | MeshErrorKind::InconsistentOrientation { .. }
            ) =>
        {
            Validation::default()
        }
        Err(e) => return Err(e),
    };
    let cut = crate::mesh::cut::cut_to_disk(mesh, &topo)?;
    let mut cm = Mesh::from_triangles(cut.positions(mesh), cut.triangles.clone())?;
    cm.source = mesh.source.clone();
    cm.face_line = mesh
        .tri_face
        .iter()
        .map(|&f| mesh.face_line.get(f as usize).copied().unwrap_or(0))
        .collect();
    cm.vertex_line = cut
        .xref
        .iter()
        .map(|&v| mesh.vertex_line.get(v as usize).copied().unwrap_or(0))
        .collect();
    let prepare = t0.elapsed().as_secs_f64();
    let inner = UnwrapOptions {
        cut: CutMode::None,
        // Pins and the fixed vertex name input vertices: their first copies keep the index.
        ..opts.clone()
    };
    // A defect found on the cut mesh is named on the input: its face and vertex (the lines
    // are the input's already).
    let mut res = unwrap(&cm, &inner, progress).map_err(|e| match e {
        Error::Mesh(mut m) => {
            m.face = m
                .face
                .map(|t| mesh.tri_face.get(t).map_or(t, |&f| f as usize));
            m.vertex = m.vertex.map(|v| cut.xref.get(v).map_or(v, |&x| x as usize));
            Error::Mesh(m)
        }
        e => e,
    })?;
    res.timings.prepare += prepare;
    res.validation = validation;
    // Every polygon corner's UV vertex: its vertex's copy in any triangle of the polygon (the
    // polygon's diagonals are never cut, so they agree).
    let mut corner = mesh.polygon_corners(&cut.triangles);
    for (j, c) in corner.iter_mut().enumerate() {
        if *c == u32::MAX {
            *c = mesh.face_vertices[j];
        }
    }
    res.xref = cut.xref;
    res.corner_uv = Some(corner);
    res.cut_mesh = Some(cm);
    Ok(res)
}
