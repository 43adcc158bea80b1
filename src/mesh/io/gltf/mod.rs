//! glTF 2.0 (`.gltf`, `.glb`) in and out, after the Khronos glTF 2.0 specification
//! (registry.khronos.org/glTF/specs/2.0/glTF-2.0.html).
//!
//! Imports only its children, `io::common`, `io::confine`, `io::atomic`, `crate::error` and
//! `crate::mesh` types.
//!
//! Reading: the GLB container is split here (errors name byte offsets), the JSON is parsed and
//! validated by the `gltf` crate, and accessors are read here with checked bounds. Primitives of
//! mode TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN are taken (strips and fans become triangles;
//! strip/fan triangles that repeat an index are dropped); POINTS and LINES primitives are
//! skipped, and kept as they are on output. Vertices are welded by exact position (f32 values,
//! `-0 == 0`) within each glTF mesh, across its primitives; different meshes stay separate.
//! Node transforms are not applied: each mesh is unwrapped once, in its own space.
//!
//! Writing edits the input's JSON as a `serde_json::Value`, so everything it holds survives;
//! each unwrapped primitive gets new accessors in which vertices are split at UV seams (every
//! attribute and morph-target attribute duplicated), a new `TEXCOORD_<uv_set>` and new indices.
//! Old accessors and buffer views keep their indices (and bytes), so whatever else refers to
//! them still works. All buffers become one: the GLB BIN chunk, or for `.gltf` an embedded
//! `data:` URI (one file, written atomically). External images (PNG, JPEG, WebP, KTX2) are
//! embedded as buffer views; others keep their URI, relative to the output.
//! UVs are written as glTF wants them: `(u, 1 - v)`, origin at the top left.
//!
//! [`read`] holds the container, JSON and accessor reading and the weld, [`write`] the edited
//! or fresh output; this file the entry points, the UV read-back and [`describe`].

mod plan;
mod read;
mod write;

pub use write::WriteOptions;

use crate::error::{Error, Result};
use crate::mesh::io::atomic::atomic_write;
use crate::mesh::io::common::{UvMesh, check_uv_args};
use crate::mesh::io::confine::{LoadOptions, read_input};
use crate::mesh::{Format, Mesh};
use ::gltf::json;
use base64::Engine as _;
use json::mesh::Semantic;
use json::validation::Checked;
use read::{err, read_asset, reload, weld};
use serde_json::Value;
use std::collections::{BTreeSet, HashMap};
use std::io::Write;
use std::path::Path;
use write::{edit, fresh, glb_bytes};

/// Loads a `.gltf` or `.glb` file as one welded mesh (see the module doc).
pub fn load(path: &Path) -> Result<Mesh> {
    let opts = LoadOptions::default();
    parse_with(&read_input(path, &opts.limits)?, path, &opts)
}

/// Parses glTF JSON or GLB `bytes`; `path` names the file in errors and is where relative
/// URIs are resolved (beside it). The mesh's `source` is `path`, its format [`Format::Gltf`].
pub fn parse(bytes: &[u8], path: &Path) -> Result<Mesh> {
    parse_with(bytes, path, &LoadOptions::default())
}

/// [`parse`] under `opts`: URIs are opened through the folder of `path`
/// ([`crate::mesh::io::confine`]), and the faces and memory the JSON plans for are checked
/// against `opts.limits` before any buffer is read.
pub fn parse_with(bytes: &[u8], path: &Path, opts: &LoadOptions) -> Result<Mesh> {
    let mut mesh = weld(&read_asset(bytes, path, opts)?)?.mesh;
    mesh.load = *opts;
    Ok(mesh)
}

/// The UVs of `mesh`, loaded from the glTF file `src`: each face corner takes `TEXCOORD_0` of
/// its original (unwelded) vertex, read as `(u, 1 - v)` to undo the writer's flip. Welded
/// vertices are split where their corners' UVs differ, as `io::load_uv_mesh` does for OBJ
/// (extra vertices appended in order of first use). Every triangle primitive needs a VEC2
/// `TEXCOORD_0` with one finite element per vertex; the file must still give `mesh`.
pub fn load_uv_mesh(mesh: &Mesh, src: &Path) -> Result<UvMesh> {
    let (asset, w) = reload(mesh, src)?;
    let n = mesh.num_vertices();
    let too_many = || err(src, "too many vertices once split at UV seams");
    let mut xref: Vec<u32> = (0..u32::try_from(n).map_err(|_| too_many())?).collect();
    let mut uv: Vec<[f64; 2]> = vec![[0.0; 2]; n];
    // UV (as bits) each welded vertex carries, once a corner has claimed it.
    let mut claimed: Vec<Option<[u64; 2]>> = vec![None; n];
    let mut extra: HashMap<(u32, [u64; 2]), u32> = HashMap::new();
    let mut corners: Vec<u32> = Vec::with_capacity(mesh.face_vertices.len());
    for p in &w.prims {
        let here = format!("meshes[{}].primitives[{}]", p.mesh, p.prim);
        let ta = asset
            .root
            .meshes
            .get(p.mesh)
            .and_then(|m| m.primitives.get(p.prim))
            .and_then(|q| q.attributes.get(&Checked::Valid(Semantic::TexCoords(0))))
            .ok_or_else(|| err(src, format!("{here}: no TEXCOORD_0 attribute, so no UVs")))?;
        let what = format!("{here}.attributes.TEXCOORD_0 (accessors[{}])", ta.value());
        let d = asset.accessor(ta.value(), &what)?;
        if d.comps != 2 || d.count != p.vertices {
            return Err(err(
                src,
                format!(
                    "{what}: {} elements of {} components, expected {} VEC2",
                    d.count, d.comps, p.vertices
                ),
            ));
        }
        for j in 3 * p.faces.start..3 * p.faces.end {
            let (Some(&o), Some(&v)) = (w.orig.get(j), w.mesh.face_vertices.get(j)) else {
                return Err(err(src, format!("{here}: corner {j} missing")));
            };
            let t = match (d.value(o as usize, 0), d.value(o as usize, 1)) {
                (Some(a), Some(b)) if a.is_finite() && b.is_finite() => [a, 1.0 - b],
                _ => {
                    return Err(err(
                        src,
                        format!("{what} element {o}: UV is missing, NaN or infinite"),
                    ));
                }
            };
            // `+ 0.0` makes -0 equal to +0.
            let key = t.map(|x| (x + 0.0).to_bits());
            let id = match claimed.get_mut(v as usize) {
                Some(c @ None) => {
                    *c = Some(key);
                    if let Some(slot) = uv.get_mut(v as usize) {
                        *slot = t;
                    }
                    v
                }
                Some(Some(k)) if *k == key => v,
                _ => match extra.get(&(v, key)) {
                    Some(&id) => id,
                    None => {
                        let id = u32::try_from(xref.len()).map_err(|_| too_many())?;
                        xref.push(v);
                        uv.push(t);
                        extra.insert((v, key), id);
                        id
                    }
                },
            };
            corners.push(id);
        }
    }
    if corners.len() != mesh.face_vertices.len() {
        return Err(err(src, "the primitives do not give every face its UVs"));
    }
    UvMesh::split(mesh, xref, uv, &corners)
}

/// What a glTF file holds, for `unfold info`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Description {
    /// `"glb"` or `"gltf"`.
    pub container: &'static str,
    pub meshes: usize,
    pub primitives: usize,
    /// Primitives read as triangles.
    pub triangle_primitives: usize,
    /// Primitives skipped (points, lines, or no triangles).
    pub skipped_primitives: usize,
    pub nodes: usize,
    pub materials: usize,
    pub accessors: usize,
    pub images: usize,
    pub animations: usize,
    pub skins: usize,
    /// Morph targets over all primitives.
    pub morph_targets: usize,
    /// Attribute semantics used by any primitive, sorted.
    pub attributes: Vec<String>,
    pub extensions_used: Vec<String>,
}

/// Describes the glTF file at `path` (reads and validates it as [`load`] does).
pub fn describe(path: &Path) -> Result<Description> {
    describe_with(path, &LoadOptions::default())
}

/// [`describe`] under `opts` (confinement and limits, as [`parse_with`]).
pub fn describe_with(path: &Path, opts: &LoadOptions) -> Result<Description> {
    let bytes = read_input(path, &opts.limits)?;
    let asset = read_asset(&bytes, path, opts)?;
    let w = weld(&asset)?;
    let r = &asset.root;
    let mut attributes = BTreeSet::new();
    let mut morph_targets = 0;
    for m in &r.meshes {
        for p in &m.primitives {
            for s in p.attributes.keys() {
                if let Checked::Valid(s) = s {
                    attributes.insert(s.to_string());
                }
            }
            morph_targets += p.targets.as_ref().map_or(0, Vec::len);
        }
    }
    Ok(Description {
        container: if asset.glb { "glb" } else { "gltf" },
        meshes: r.meshes.len(),
        primitives: r.meshes.iter().map(|m| m.primitives.len()).sum(),
        triangle_primitives: w.prims.len(),
        skipped_primitives: w.skipped.len(),
        nodes: r.nodes.len(),
        materials: r.materials.len(),
        accessors: r.accessors.len(),
        images: r.images.len(),
        animations: r.animations.len(),
        skins: r.skins.len(),
        morph_targets,
        attributes: attributes.into_iter().collect(),
        extensions_used: r.extensions_used.clone(),
    })
}

/// Writes `mesh` as glTF (`.glb` if `out` ends so, any case; `.gltf` JSON otherwise) with the
/// UVs `uv`, `corner[j]` naming the UV of polygon corner `j` (`face_vertices` order), or one UV
/// per vertex without `corner` — the contract of `io::write_obj_with_uv_corners`.
///
/// A mesh loaded from glTF is written as its source edited (the source is re-read and
/// re-welded, and must still give `mesh`: typed error otherwise); any other mesh as a fresh
/// glTF with POSITION, TEXCOORD_0 and indices. Atomic; `out` must not be the source.
pub fn write_gltf_with_uv_corners(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
) -> Result<()> {
    write_gltf_with_uv_corners_opts(mesh, uv, corner, out, &WriteOptions::default())
}

/// As [`write_gltf_with_uv_corners`], with options (the UV set).
pub fn write_gltf_with_uv_corners_opts(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
    opts: &WriteOptions,
) -> Result<()> {
    check_uv_args(mesh, uv, corner, out)?;
    let glb = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let (json, bin) = match (&mesh.source, mesh.format) {
        (Some(src), Format::Gltf) => {
            let (asset, w) = reload(mesh, src)?;
            edit(&asset, &w, uv, corner, opts)?
        }
        _ => fresh(mesh, uv, corner, opts)?,
    };
    let bytes = if glb {
        glb_bytes(&json, &bin)?
    } else {
        let mut json = json;
        if !bin.is_empty() {
            let uri = format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&bin)
            );
            if let Some(b) = json.pointer_mut("/buffers/0") {
                b["uri"] = Value::from(uri);
            }
        }
        serde_json::to_vec_pretty(&json).map_err(|e| Error::Invalid(e.to_string()))?
    };
    atomic_write(out, |w| w.write_all(&bytes).map_err(|e| Error::io(out, e)))
}

#[cfg(test)]
mod tests {
    use super::read::{percent_decode, split_container};
    use super::*;
    use serde_json::json as js;

    fn tri_gltf(indices: &[u16], positions: &[[f32; 3]], mode: u32) -> Vec<u8> {
        let mut bin = Vec::new();
        for p in positions {
            for x in p {
                bin.extend_from_slice(&x.to_le_bytes());
            }
        }
        let plen = bin.len();
        for i in indices {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bin)
        );
        let v = js!({
            "asset": {"version": "2.0"},
            "buffers": [{"byteLength": bin.len(), "uri": uri}],
            "bufferViews": [
                {"buffer": 0, "byteLength": plen},
                {"buffer": 0, "byteOffset": plen, "byteLength": bin.len() - plen}
            ],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3",
                 "min": [-10.0, -10.0, -10.0], "max": [10.0, 10.0, 10.0]},
                {"bufferView": 1, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}
            ],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": mode}]}]
        });
        serde_json::to_vec(&v).unwrap()
    }

    const QUAD: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];

    #[test]
    fn strip_and_fan_become_triangles() {
        let p = Path::new("t.gltf");
        // Strip 0 1 3 2: triangles (0,1,3) and (1,2,3) by the spec's odd-triangle rule.
        let m = parse(&tri_gltf(&[0, 1, 3, 2], &QUAD, 5), p).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 3], [1, 2, 3]]);
        // Fan 0 1 2 3: (1,2,0) and (2,3,0).
        let m = parse(&tri_gltf(&[0, 1, 2, 3], &QUAD, 6), p).unwrap();
        assert_eq!(m.triangles, vec![[1, 2, 0], [2, 3, 0]]);
        // Points are skipped: no faces.
        let m = parse(&tri_gltf(&[0, 1, 2, 3], &QUAD, 0), p).unwrap();
        assert_eq!(m.num_faces(), 0);
    }

    #[test]
    fn welds_duplicate_positions_and_signed_zero() {
        let pos = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let m = parse(&tri_gltf(&[0, 1, 2, 3, 4, 5], &pos, 4), Path::new("t.gltf")).unwrap();
        assert_eq!(m.num_vertices(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [2, 1, 3]]);
    }

    #[test]
    fn bad_index_and_nan_are_typed() {
        let p = Path::new("t.gltf");
        let e = parse(&tri_gltf(&[0, 1, 4], &QUAD, 4), p).unwrap_err();
        let s = e.to_string();
        assert!(
            matches!(e, Error::Parse { .. }) && s.contains("meshes[0].primitives[0].indices"),
            "{s}"
        );
        let mut q = QUAD;
        q[2][1] = f32::NAN;
        let s = parse(&tri_gltf(&[0, 1, 2], &q, 4), p)
            .unwrap_err()
            .to_string();
        assert!(s.contains("NaN") && s.contains("element 2"), "{s}");
    }

    #[test]
    fn glb_header_errors_name_offsets() {
        let mut g = glb_bytes(&js!({"asset": {"version": "2.0"}}), &[1, 2, 3]).unwrap();
        assert_eq!(g.len() % 4, 0);
        let s = split_container(&g[..10], Path::new("x.glb"))
            .unwrap_err()
            .to_string();
        assert!(s.contains("byte offset 8"), "{s}");
        g[4] = 1;
        let s = split_container(&g, Path::new("x.glb"))
            .unwrap_err()
            .to_string();
        assert!(s.contains("version 1"), "{s}");
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("a%2"), None);
    }
}
