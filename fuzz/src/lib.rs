//! Shared body of the reader fuzz targets.

use std::path::Path;
use unfold::mesh::validate::validate;
use unfold::mesh::{Format, Topology, io};

/// Parses `data` as `format` the way `io::load` does; on success builds the topology and
/// validates. Any error must be typed and name the file; a panic is a finding.
pub fn parse_and_check(data: &[u8], format: Format, name: &str) {
    let path = Path::new(name);
    match io::parse_bytes(data, format, path) {
        Ok(mesh) => {
            let nv = mesh.num_vertices();
            assert!(mesh.face_vertices.iter().all(|&v| (v as usize) < nv));
            let topo = Topology::new(&mesh);
            if let Err(e) = validate(&mesh, &topo) {
                assert!(e.to_string().contains(name), "{e}");
            }
        }
        Err(e) => assert!(e.to_string().starts_with(name), "{e}"),
    }
}
