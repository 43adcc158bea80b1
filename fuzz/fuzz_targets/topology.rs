#![no_main]

//! Bytes to a small triangle list (first byte: vertex count 3..=34; then three bytes per
//! triangle, each an index modulo the vertex count), positions on a fixed pseudo-random
//! cloud; then topology, validation and, for meshes that validate, the cut to disks (each
//! component of the result must be a disk).

use libfuzzer_sys::fuzz_target;
use unfold::mesh::cut::cut_to_disk;
use unfold::mesh::validate::validate;
use unfold::{Mesh, Topology};

fuzz_target!(|data: &[u8]| {
    let Some((&n, rest)) = data.split_first() else {
        return;
    };
    let nv = 3 + u32::from(n % 32);
    let positions: Vec<[f64; 3]> = (0..nv)
        .map(|i| {
            let h = (i as f64 + 1.0) * 0.618_033_988_749;
            [h.fract(), (h * 7.0).fract(), (h * 13.0).fract() * 0.25]
        })
        .collect();
    let tris: Vec<[u32; 3]> = rest
        .chunks_exact(3)
        .take(200)
        .map(|c| [0, 1, 2].map(|k| u32::from(c[k]) % nv))
        .collect();
    let Ok(mesh) = Mesh::from_triangles(positions, tris) else {
        return;
    };
    let topo = Topology::new(&mesh);
    if validate(&mesh, &topo).is_ok()
        && let Ok(cut) = cut_to_disk(&mesh, &topo)
    {
        assert_eq!(cut.triangles.len(), mesh.num_triangles());
        assert!(cut.xref.iter().all(|&v| v < nv));
        // Every component of the cut is a disk, as `Topology` sees it.
        if let Ok(cm) = Mesh::from_triangles(cut.positions(&mesh), cut.triangles.clone()) {
            let ct = Topology::new(&cm);
            for c in &ct.components {
                assert_eq!((c.euler, c.boundary_loops.len()), (1, 1), "{c:?}");
            }
        }
    }
});
