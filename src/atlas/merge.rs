//! Absorbing small charts into a neighbour after the splits: a split peels off what the map of
//! the whole could not hold, and often leaves slivers of a few triangles that cost a chart
//! each. A small chart `S` joins the neighbour `N` it shares most edges with when `S`
//! flattens against `N`'s map: `S`'s vertices on the shared edges are pinned at `N`'s UVs and
//! the rest minimise the conformal energy over `S` (LSCM with many pins, Lévy et al. 2002);
//! the union is kept only if it is a valid chart by the same test as every other chart
//! (every triangle positive, rings winding once, no boundary crossings, stretch and fill
//! bounds). Charts are tried smallest first, ties by position, so the result is the same
//! whatever the number of threads.
//!
//! Imports `super::chart`, `geometry`, `mesh`, `methods` (`Prepared` and LSCM's conformal Hessian)
//! and `solve`; never `super::build` or `super::split`.

use faer::Mat;

use super::chart::{AtlasOptions, Piece, rect_fill, valid};
use crate::geometry::Frames;
use crate::mesh::topology::NONE;
use crate::mesh::{Mesh, Topology};
use crate::methods::Prepared;
use crate::methods::lscm::conformal_hessian;
use crate::solve::assemble::{Layout, Triplets};
use crate::solve::cholesky::Cholesky;

/// Charts under this share of the mesh's 3D area are tried for absorption (larger ones, even
/// of a few hundred triangles, are better packed on their own: absorbed, they grow odd
/// shapes).
pub const SMALL_SHARE: f64 = 0.002;

/// How much more stretch (L2² − 1) the union may have than the two charts apart.
const STRETCH_SLACK: f64 = 0.1;

/// Or how much the atlas's stretch (its `L2² − 1`) may grow by one absorption.
const ATLAS_SLACK: f64 = 1e-5;

/// How much of the small chart's own rectangle the union's rectangle may grow by.
const RECT_SLACK: f64 = 4.0;

/// Largest neighbour (triangles) a small chart is tried against.
const MAX_NEIGHBOUR: usize = 100_000;

/// Neighbours tried per small chart, most shared edges first.
const NEIGHBOURS_TRIED: usize = 2;

/// `pieces` with each chart under `small` of the area absorbed into a neighbour where the
/// union is valid (module docs), and how many were; the others in their order, the absorbing
/// chart where it was. `topo` is the input mesh's topology, `area` its triangles' 3D areas,
/// `total` their sum.
pub(super) fn absorb_small(
    pieces: &[&Piece],
    mesh: &Mesh,
    topo: &Topology,
    area: &[f64],
    opts: &AtlasOptions,
    total: f64,
    small: f64,
) -> (Vec<Piece>, usize) {
    let mut out: Vec<Piece> = pieces.iter().map(|&p| p.clone()).collect();
    let nt = mesh.num_triangles();
    // Chart of each input triangle and its position in the chart.
    let mut owner = vec![NONE; nt];
    let mut slot = vec![0u32; nt];
    for (c, p) in out.iter().enumerate() {
        for (i, &t) in p.tris.iter().enumerate() {
            owner[t as usize] = c as u32;
            slot[t as usize] = i as u32;
        }
    }
    let chart_area = |p: &Piece| p.tris.iter().map(|&t| area[t as usize]).sum::<f64>();
    let mut order: Vec<(f64, usize)> = out
        .iter()
        .enumerate()
        .map(|(c, p)| (chart_area(p), c))
        .filter(|&(a, _)| a < small * total)
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut alive = vec![true; out.len()];
    let mut absorbed = 0;
    for (_, s) in order {
        // A chart that absorbed others may have grown past the bound.
        if !alive[s] || chart_area(&out[s]) >= small * total {
            continue;
        }
        let mut shared: Vec<(usize, u32)> = Vec::new();
        for &t in &out[s].tris {
            for k in 0..3 {
                let tw = topo.twin[3 * t as usize + k];
                if tw == NONE {
                    continue;
                }
                let c = owner[tw as usize / 3];
                if c as usize != s && c != NONE {
                    match shared.iter_mut().find(|e| e.1 == c) {
                        Some(e) => e.0 += 1,
                        None => shared.push((1, c)),
                    }
                }
            }
        }
        shared.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        for &(_, n) in shared.iter().take(NEIGHBOURS_TRIED) {
            let n = n as usize;
            // Each try checks the whole union: neighbours past this size are not tried.
            if out[n].tris.len() > MAX_NEIGHBOUR {
                continue;
            }
            let Some(m) = merged(
                &out[n], &out[s], n as u32, mesh, topo, &owner, &slot, opts, total,
            ) else {
                continue;
            };
            let base = out[n].tris.len() as u32;
            for (i, &t) in out[s].tris.iter().enumerate() {
                owner[t as usize] = n as u32;
                slot[t as usize] = base + i as u32;
            }
            out[n] = m;
            out[s].tris.clear();
            alive[s] = false;
            absorbed += 1;
            break;
        }
    }
    let kept = out
        .into_iter()
        .zip(alive)
        .filter_map(|(p, a)| a.then_some(p))
        .collect();
    (kept, absorbed)
}

/// The union of chart `n` (index `ni`) and the small chart `s` with `s` flattened against
/// `n`'s map (module docs), if it is a valid chart.
#[allow(clippy::too_many_arguments)]
fn merged(
    n: &Piece,
    s: &Piece,
    ni: u32,
    mesh: &Mesh,
    topo: &Topology,
    owner: &[u32],
    slot: &[u32],
    opts: &AtlasOptions,
    total: f64,
) -> Option<Piece> {
    // Each UV vertex of `s` on an edge shared with `n`, pinned at its UV vertex in `n`.
    // Half-edge `3t + k` runs from corner `k` to `k + 1`; its twin from the twin triangle's
    // corner `k'` to `k' + 1`, so corner `k` meets corner `k' + 1` and `k + 1` meets `k'`.
    let mut pin = vec![NONE; s.uv.len()];
    let mut taken = std::collections::HashMap::new();
    for (i, &t) in s.tris.iter().enumerate() {
        for k in 0..3 {
            let tw = topo.twin[3 * t as usize + k];
            if tw == NONE || owner[tw as usize / 3] != ni {
                continue;
            }
            let (t2, k2) = (tw as usize / 3, tw as usize % 3);
            let nl = n.local.get(slot[t2] as usize)?;
            let sl = s.local[i];
            for (a, b) in [(sl[k], nl[(k2 + 1) % 3]), (sl[(k + 1) % 3], nl[k2])] {
                let pa = &mut pin[a as usize];
                if *pa == NONE {
                    *pa = b;
                } else if *pa != b {
                    // `n` has a seam where `s` has none: no single place for the vertex.
                    return None;
                }
                // Two vertices of `s` on one vertex of `n` would fold `s` onto itself.
                if *taken.entry(b).or_insert(a) != a {
                    return None;
                }
            }
        }
    }
    let pinned: Vec<usize> = (0..pin.len()).filter(|&v| pin[v] != NONE).collect();
    if pinned.len() < 2 {
        return None;
    }
    // LSCM over `s` with the pinned vertices at `n`'s UVs.
    let positions: Vec<[f64; 3]> = s.xref.iter().map(|&v| mesh.positions[v as usize]).collect();
    let sub = Mesh::from_triangles(positions, s.local.clone()).ok()?;
    let p = Prepared::new(sub);
    let ns = s.uv.len();
    let layout = Layout::new(2 * ns, pinned.iter().flat_map(|&v| [2 * v, 2 * v + 1]));
    let value = |i: usize| n.uv[pin[i / 2] as usize][i % 2];
    let mut trip = Triplets::new(true);
    let mut rhs = Mat::<f64>::zeros(layout.free, 1);
    conformal_hessian(&p, |r, c, v| match (layout.get(r), layout.get(c)) {
        (Some(fr), Some(fc)) => trip.push(fr, fc, v),
        (Some(fr), None) => rhs[(fr, 0)] -= v * value(c),
        _ => {}
    });
    let mut suv = vec![[0.0f64; 2]; ns];
    if layout.free > 0 {
        let a = trip.build(layout.free).ok()?;
        let chol = Cholesky::new(a.as_ref()).ok()?;
        chol.solve_refined(a.as_ref(), rhs.as_mut(), 1);
        for (i, x) in suv.iter_mut().enumerate() {
            for o in 0..2 {
                x[o] = match layout.get(2 * i + o) {
                    Some(f) => rhs[(f, 0)],
                    None => value(2 * i + o),
                };
            }
        }
    } else {
        for (i, x) in suv.iter_mut().enumerate() {
            *x = [value(2 * i), value(2 * i + 1)];
        }
    }
    if suv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
        return None;
    }
    // The union: `n`'s vertices, then `s`'s free ones.
    let mut map = vec![0u32; ns];
    let mut xref = n.xref.clone();
    let mut uv = n.uv.clone();
    for v in 0..ns {
        if pin[v] == NONE {
            map[v] = uv.len() as u32;
            uv.push(suv[v]);
            xref.push(s.xref[v]);
        } else {
            map[v] = pin[v];
        }
    }
    let mut local = n.local.clone();
    local.extend(s.local.iter().map(|t| t.map(|v| map[v as usize])));
    let mut tris = n.tris.clone();
    tris.extend_from_slice(&s.tris);
    let positions: Vec<[f64; 3]> = xref.iter().map(|&v| mesh.positions[v as usize]).collect();
    let um = Mesh::from_triangles(positions, local.clone()).ok()?;
    let ut = Topology::new(&um);
    if ut.components.len() != 1
        || !ut.non_manifold_vertices.is_empty()
        || !ut.orientation_flips.is_empty()
        || !ut.non_manifold_edges.is_empty()
    {
        return None;
    }
    let frames = Frames::new(&um);
    let (uv, stretch) = valid(&um, &local, &uv, &frames, Some(&ut), opts, total).ok()?;
    // The union may not stretch more than the two charts did apart (L2² − 1 by area), up to
    // STRETCH_SLACK: a chart split off for its distortion stays off.
    let (an, asm) = (&frames.area[..n.tris.len()], &frames.area[n.tris.len()..]);
    let (an, asm): (f64, f64) = (an.iter().sum(), asm.iter().sum());
    let apart =
        (an * (n.stretch * n.stretch - 1.0) + asm * (s.stretch * s.stretch - 1.0)) / (an + asm);
    let grown = (an + asm) * (stretch * stretch - 1.0 - apart) / total;
    if !(stretch * stretch - 1.0 <= apart.max(0.0) * (1.0 + STRETCH_SLACK) + 1e-9
        || grown <= ATLAS_SLACK)
    {
        return None;
    }
    // Nor take much more room on the page than the two did apart (minimum-area rectangles):
    // a sliver on a chart's side can double its rectangle.
    let rect = |uv: &[[f64; 2]], a: f64| a / rect_fill(uv, a);
    if !(rect(&uv, an + asm) <= rect(&n.uv, an) + RECT_SLACK * rect(&s.uv, asm)) {
        return None;
    }
    Some(Piece {
        tris,
        xref,
        local,
        uv,
        stretch,
        method: n.method,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atlas::chart::ChartMethod;

    /// A 4 × 4 grid of unit squares (two triangles each) in z = 0, with the corner vertex
    /// (4, 4) lifted to height `lift`.
    fn grid(lift: f64) -> Mesh {
        let mut pos = Vec::new();
        for j in 0..5 {
            for i in 0..5 {
                let z = if (i, j) == (4, 4) { lift } else { 0.0 };
                pos.push([i as f64, j as f64, z]);
            }
        }
        let mut tris = Vec::new();
        for j in 0..4u32 {
            for i in 0..4u32 {
                let v = j * 5 + i;
                tris.push([v, v + 1, v + 6]);
                tris.push([v, v + 6, v + 5]);
            }
        }
        Mesh::from_triangles(pos, tris).unwrap()
    }

    /// A chart of `mesh` over input triangles `tris`, laid out at the xy coordinates turned
    /// by `angle` and moved by `shift` (its own place, as a separately flattened chart).
    fn piece(mesh: &Mesh, tris: &[u32], angle: f64, shift: [f64; 2]) -> Piece {
        let mut xref = Vec::new();
        let mut local = Vec::new();
        for &t in tris {
            local.push(mesh.triangles[t as usize].map(
                |v| match xref.iter().position(|&x| x == v) {
                    Some(i) => i as u32,
                    None => {
                        xref.push(v);
                        xref.len() as u32 - 1
                    }
                },
            ));
        }
        let (s, c) = angle.sin_cos();
        let uv = xref
            .iter()
            .map(|&v| {
                let p = mesh.positions[v as usize];
                [
                    c * p[0] - s * p[1] + shift[0],
                    s * p[0] + c * p[1] + shift[1],
                ]
            })
            .collect();
        Piece {
            tris: tris.to_vec(),
            xref,
            local,
            uv,
            stretch: 1.0,
            method: ChartMethod::Arap,
        }
    }

    fn run(lift: f64) -> (Mesh, Vec<Piece>, usize) {
        let mesh = grid(lift);
        let topo = Topology::new(&mesh);
        let area = Frames::new(&mesh).area;
        let total: f64 = area.iter().sum();
        // The corner square (triangles 30 and 31) is the small chart.
        let big: Vec<u32> = (0..30).collect();
        let n = piece(&mesh, &big, 0.0, [0.0, 0.0]);
        let s = piece(&mesh, &[30, 31], 0.7, [10.0, 3.0]);
        // No stretch-share or fill bound on the union: only this module's own tests decide.
        let opts = AtlasOptions {
            stretch_share: None,
            min_fill: None,
            ..AtlasOptions::default()
        };
        let (out, absorbed) = absorb_small(&[&n, &s], &mesh, &topo, &area, &opts, total, 0.5);
        (mesh, out, absorbed)
    }

    #[test]
    fn a_flat_corner_joins_its_neighbour_in_place() {
        // Planar: the pinned LSCM puts the free corner exactly where the plane has it.
        let (mesh, out, absorbed) = run(0.0);
        assert_eq!((out.len(), absorbed), (1, 1));
        let p = &out[0];
        let mut tris = p.tris.clone();
        tris.sort_unstable();
        assert_eq!(tris, (0..32).collect::<Vec<u32>>());
        // One UV vertex per grid vertex (no seam left), each at its xy position.
        assert_eq!(p.uv.len(), 25);
        for (i, &v) in p.xref.iter().enumerate() {
            let q = mesh.positions[v as usize];
            assert!((p.uv[i][0] - q[0]).abs() < 1e-9 && (p.uv[i][1] - q[1]).abs() < 1e-9);
        }
        for (t, l) in p.tris.iter().zip(&p.local) {
            assert_eq!(l.map(|v| p.xref[v as usize]), mesh.triangles[*t as usize]);
        }
        assert!((p.stretch - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_stretched_corner_stays_a_chart_of_its_own() {
        // Lifted by 3, the corner's triangles are long and thin in 3D, but pinned to the
        // unit square's corner they would be squashed: the union stretches far more than the
        // two charts apart, so the small chart is kept.
        let (_, out, absorbed) = run(3.0);
        assert_eq!((out.len(), absorbed), (2, 0));
        assert_eq!(out[1].tris, vec![30, 31]);
    }
}
