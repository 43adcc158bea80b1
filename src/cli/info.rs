//! `unfold info`: topology, validation, the defects the atlas would repair, and glTF's own
//! counts, as text or as the typed [`crate::report::InfoReport`].
//!
//! Imports `mesh` (io, topology, validation, repair), `geometry`, `report` and `error`; only
//! `cli` imports it.

use std::path::Path;

use crate::error::Result;
use crate::mesh::{Topology, io, validate::validate};
use crate::report::SCHEMA_VERSION;

/// Prints what `unfold info` shows of the mesh at `path`, read under `load`.
pub(super) fn info(path: &Path, as_json: bool, load: &io::LoadOptions) -> Result<()> {
    let mesh = io::load_with(path, load)?;
    let topo = Topology::new(&mesh);
    let verdict = validate(&mesh, &topo);
    let loops: Vec<usize> = topo.boundary_loops.iter().map(|l| l.len()).collect();
    let gltf = match mesh.format {
        crate::mesh::Format::Gltf => Some(crate::mesh::gltf::describe_with(path, load)?),
        _ => None,
    };
    let atlas_view = crate::mesh::repair::RepairOptions {
        materials: true,
        hard_angle: None,
        reorient: true,
    };
    // What the atlas would repair (it repairs only where `needs_repair` says so).
    let repair = if crate::mesh::repair::needs_repair(&mesh, &topo, &atlas_view) {
        crate::mesh::repair::repair(&mesh, &topo, &atlas_view).report
    } else {
        Default::default()
    };
    let zero_area = crate::geometry::Frames::new(&mesh)
        .area
        .iter()
        .filter(|&&a| !(a > 0.0))
        .count();
    let repeated = (0..mesh.num_faces())
        .filter(|&f| {
            let c = mesh.face(f);
            (1..c.len()).any(|i| c[..i].contains(&c[i]))
        })
        .count();
    // An angle under 1° or over 179° (a needle or a cap): its sine, 2A over the product of its
    // two edges, under sin 1°.
    let sin_1deg = 1f64.to_radians().sin();
    let slivers = (mesh.triangles.iter())
        .filter(|t| {
            let p = t.map(|v| glam::DVec3::from_array(mesh.positions[v as usize]));
            let twice = (p[1] - p[0]).cross(p[2] - p[0]).length();
            twice > 0.0
                && (0..3).any(|k| {
                    let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                    twice / (a.length() * b.length()) < sin_1deg
                })
        })
        .count();
    let v = crate::report::InfoReport {
        schema_version: SCHEMA_VERSION,
        file: path,
        format: mesh.format,
        gltf: gltf.clone(),
        vertices: mesh.num_vertices(),
        faces: mesh.num_faces(),
        triangles: mesh.num_triangles(),
        polygons_triangulated: mesh.num_polygons_triangulated(),
        unreferenced_vertices: topo.unreferenced.len(),
        edges: topo.num_edges,
        euler_characteristic: topo.euler(),
        components: &topo.components,
        boundary_loops: loops.clone(),
        non_manifold_edges: topo.non_manifold_edges.len(),
        non_manifold_vertices: topo.non_manifold_vertices.len(),
        orientation_flips: topo.orientation_flips.len(),
        duplicate_triangles: crate::mesh::repair::duplicate_triangles(&mesh),
        zero_area_triangles: zero_area,
        faces_with_repeated_vertex: repeated,
        sliver_triangles: slivers,
        repair: repair.clone(),
        manifold: topo.is_manifold(),
        valid: verdict.is_ok(),
        error: verdict.as_ref().err().map(|e| e.to_string()),
    };
    if as_json {
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    println!("{}", path.display());
    let format = serde_json::to_value(mesh.format)
        .ok()
        .and_then(|f| f.as_str().map(str::to_string))
        .unwrap_or_default();
    println!("  format {format}");
    if let Some(d) = &gltf {
        println!(
            "  glTF ({}): meshes {}  primitives {} ({} with triangles, {} skipped)  nodes {}  materials {}  morph targets {}  attributes {}",
            d.container,
            d.meshes,
            d.primitives,
            d.triangle_primitives,
            d.skipped_primitives,
            d.nodes,
            d.materials,
            d.morph_targets,
            d.attributes.join(" ")
        );
    }
    println!(
        "  vertices {}  faces {}  triangles {} ({} polygons triangulated)",
        mesh.num_vertices(),
        mesh.num_faces(),
        mesh.num_triangles(),
        mesh.num_polygons_triangulated()
    );
    println!(
        "  edges {}  Euler characteristic {}  unreferenced vertices {}",
        topo.num_edges,
        topo.euler(),
        topo.unreferenced.len()
    );
    println!("  components {}", topo.components.len());
    for (i, c) in topo.components.iter().enumerate().take(20) {
        println!(
            "    #{i}: V {} E {} F {}  chi {}  boundary loops {}  genus {}",
            c.vertices,
            c.edges,
            c.triangles,
            c.euler,
            c.boundary_loops.len(),
            c.genus
        );
    }
    if topo.components.len() > 20 {
        println!("    ... {} more", topo.components.len() - 20);
    }
    println!(
        "  boundary loops {} (lengths {:?}{})",
        loops.len(),
        &loops[..loops.len().min(10)],
        if loops.len() > 10 { ", ..." } else { "" }
    );
    println!(
        "  non-manifold edges {}  non-manifold vertices {}  orientation flips {}",
        topo.non_manifold_edges.len(),
        topo.non_manifold_vertices.len(),
        topo.orientation_flips.len()
    );
    println!(
        "  duplicate triangles {}  zero-area triangles {}  faces repeating a vertex {}  slivers (an angle under 1°) {}",
        v.duplicate_triangles, v.zero_area_triangles, repeated, slivers
    );
    if repair.any() {
        println!(
            "  atlas repair: {} non-manifold edges paired ({} faces left as seams), {} faces reoriented, {} orientation seams, {} material and {} hard-edge seams, {} vertices added, {} faces detached, {} pieces added",
            repair.non_manifold_edges,
            repair.unpaired_faces,
            repair.faces_reoriented,
            repair.orientation_seams,
            repair.material_seams,
            repair.hard_edge_seams,
            repair.vertices_added,
            repair.faces_detached,
            repair.pieces_added
        );
    }
    match verdict {
        Ok(_) => println!("  valid: yes"),
        Err(e) => println!("  valid: no: {e}"),
    }
    Ok(())
}
