//! glTF in and out: a flat-shaded cube with every kind of attribute, a morph target, a skin,
//! an animation, an image, an unknown extension and extras, made here; welding on load; the
//! written file read back through the `gltf` crate's own accessor readers (a second path) and
//! compared with the fixture's arrays; compressed and hostile inputs give typed errors.

use base64::Engine as _;
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use unfold::Error;
use unfold::atlas::{AtlasOptions, atlas};
use unfold::mesh::gltf::{WriteOptions, describe, parse, write_gltf_with_uv_corners_opts};
use unfold::mesh::{Format, Mesh, Topology, io};

/// One vertex of the fixture.
#[derive(Clone, Copy, Debug)]
struct V {
    p: [f32; 3],
    n: [f32; 3],
    color: [u16; 3],
    joints: [u8; 4],
    weights: [f32; 4],
    uv1: [f32; 2],
    dp: [f32; 3],
    dn: [f32; 3],
}

const FACES: [([[f32; 3]; 4], [f32; 3]); 6] = [
    (
        [[1., 0., 0.], [1., 1., 0.], [1., 1., 1.], [1., 0., 1.]],
        [1., 0., 0.],
    ),
    (
        [[0., 0., 0.], [0., 0., 1.], [0., 1., 1.], [0., 1., 0.]],
        [-1., 0., 0.],
    ),
    (
        [[0., 1., 0.], [0., 1., 1.], [1., 1., 1.], [1., 1., 0.]],
        [0., 1., 0.],
    ),
    (
        [[0., 0., 0.], [1., 0., 0.], [1., 0., 1.], [0., 0., 1.]],
        [0., -1., 0.],
    ),
    (
        [[0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]],
        [0., 0., 1.],
    ),
    (
        [[0., 0., 0.], [0., 1., 0.], [1., 1., 0.], [1., 0., 0.]],
        [0., 0., -1.],
    ),
];

/// The fixture's two cube primitives: (vertices, triangles as vertex indices).
/// Primitive 0 is indexed (faces 0..3, 4 vertices each); primitive 1 is not (faces 3..6,
/// 3 vertices per triangle).
fn cube_prims() -> Vec<(Vec<V>, Vec<[u32; 3]>)> {
    let mut out = Vec::new();
    let mut id = 0u16;
    let mut vert = |p: [f32; 3], n: [f32; 3]| {
        id += 1;
        let i = id as f32;
        V {
            p,
            n,
            color: [id * 1000, 65535 - id * 7, id],
            joints: [0, (id % 3) as u8, 0, 0],
            weights: [1.0 - i / 64.0, i / 64.0, 0.0, 0.0],
            uv1: [i / 40.0, 1.0 - i / 40.0],
            dp: [0.0, 0.0, i / 100.0],
            dn: [i / 1000.0, 0.0, 0.0],
        }
    };
    let (mut v0, mut t0) = (Vec::new(), Vec::new());
    for (c, n) in &FACES[..3] {
        let b = v0.len() as u32;
        for p in c {
            v0.push(vert(*p, *n));
        }
        t0.push([b, b + 1, b + 2]);
        t0.push([b, b + 2, b + 3]);
    }
    out.push((v0, t0));
    let (mut v1, mut t1) = (Vec::new(), Vec::new());
    for (c, n) in &FACES[3..] {
        for tri in [[0, 1, 2], [0, 2, 3]] {
            let b = v1.len() as u32;
            for k in tri {
                v1.push(vert(c[k], *n));
            }
            t1.push([b, b + 1, b + 2]);
        }
    }
    out.push((v1, t1));
    out
}

/// The separate triangle of mesh 1 (on a cube face, but another mesh: not welded).
const TRI: [[f32; 3]; 3] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.]];
const PNG: &[u8] = b"\x89PNG\r\n\x1a\nnot really an image, but bytes to keep";

struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(s) = stride {
            v["byteStride"] = s.into();
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }
    fn acc(&mut self, bytes: &[u8], stride: Option<usize>, a: Value) -> usize {
        let v = self.view(bytes, stride);
        let mut a = a;
        a["bufferView"] = v.into();
        self.accessors.push(a);
        self.accessors.len() - 1
    }
    fn f32s(&mut self, vals: &[f32], count: usize, ty: &str, minmax: bool) -> usize {
        let bytes: Vec<u8> = vals.iter().flat_map(|x| x.to_le_bytes()).collect();
        let mut a = json!({"componentType": 5126, "count": count, "type": ty});
        if minmax {
            let k = vals.len() / count;
            let lo: Vec<f32> = (0..k)
                .map(|c| (0..count).map(|i| vals[i * k + c]).fold(f32::MAX, f32::min))
                .collect();
            let hi: Vec<f32> = (0..k)
                .map(|c| (0..count).map(|i| vals[i * k + c]).fold(f32::MIN, f32::max))
                .collect();
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.acc(&bytes, None, a)
    }
}

/// The fixture: JSON and the one binary buffer.
fn fixture() -> (Value, Vec<u8>) {
    let mut b = Builder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut prims = Vec::new();
    for (pi, (vs, ts)) in cube_prims().iter().enumerate() {
        let n = vs.len();
        let flat = |f: &dyn Fn(&V) -> Vec<f32>| vs.iter().flat_map(f).collect::<Vec<f32>>();
        let pos = b.f32s(&flat(&|v| v.p.to_vec()), n, "VEC3", true);
        let nrm = b.f32s(&flat(&|v| v.n.to_vec()), n, "VEC3", false);
        // COLOR_0: normalised u16 VEC3 (6 bytes) in a view of stride 8.
        let col: Vec<u8> = vs
            .iter()
            .flat_map(|v| {
                let mut e: Vec<u8> = v.color.iter().flat_map(|c| c.to_le_bytes()).collect();
                e.extend([0xAA, 0xBB]);
                e
            })
            .collect();
        let col = b.acc(
            &col,
            Some(8),
            json!({"componentType": 5123, "normalized": true, "count": n, "type": "VEC3"}),
        );
        let jb: Vec<u8> = vs.iter().flat_map(|v| v.joints).collect();
        let joints = b.acc(
            &jb,
            None,
            json!({"componentType": 5121, "count": n, "type": "VEC4"}),
        );
        let weights = b.f32s(&flat(&|v| v.weights.to_vec()), n, "VEC4", false);
        let uv1 = b.f32s(&flat(&|v| v.uv1.to_vec()), n, "VEC2", false);
        let ids: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let id = b.f32s(&ids, n, "SCALAR", true);
        let dp = b.f32s(&flat(&|v| v.dp.to_vec()), n, "VEC3", true);
        let dn = b.f32s(&flat(&|v| v.dn.to_vec()), n, "VEC3", false);
        let mut prim = json!({
            "attributes": {"POSITION": pos, "NORMAL": nrm, "COLOR_0": col, "JOINTS_0": joints,
                           "WEIGHTS_0": weights, "TEXCOORD_1": uv1, "_ID": id},
            "targets": [{"POSITION": dp, "NORMAL": dn}],
            "material": 0,
            "extras": {"primitive": pi},
        });
        if pi == 0 {
            let ib: Vec<u8> = ts
                .iter()
                .flatten()
                .flat_map(|&i| (i as u16).to_le_bytes())
                .collect();
            let ia = b.acc(
                &ib,
                None,
                json!({"componentType": 5123, "count": ib.len() / 2, "type": "SCALAR"}),
            );
            prim["indices"] = ia.into();
        }
        prims.push(prim);
    }
    let tri: Vec<f32> = TRI.iter().flatten().copied().collect();
    let tpos = b.f32s(&tri, 3, "VEC3", true);
    let times = b.f32s(&[0.0, 1.0], 2, "SCALAR", true);
    let moves = b.f32s(&[0.0, 0.0, 0.0, 0.0, 2.0, 0.0], 2, "VEC3", false);
    let img = b.view(PNG, None);
    let j = json!({
        "asset": {"version": "2.0", "generator": "unfold test fixture"},
        "extensionsUsed": ["EXT_whatever"],
        "extensions": {"EXT_whatever": {"data": [1, 2.5, "x", {"k": null}], "nested": {"a": [true]}}},
        "extras": {"root": "kept", "n": 12345678901u64},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "cube", "mesh": 0, "skin": 0, "children": [1], "extras": {"node": 0}},
            {"name": "tri", "mesh": 1, "translation": [3.0, 0.0, 0.0]}
        ],
        "skins": [{"joints": [1]}],
        "meshes": [
            {"name": "cube", "primitives": prims, "weights": [0.5], "extras": {"mesh": "cube"}},
            {"primitives": [{"attributes": {"POSITION": tpos}}]}
        ],
        "materials": [{"name": "m", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}},
                       "extras": {"material": 1}}],
        "textures": [{"source": 0}],
        "images": [{"bufferView": img, "mimeType": "image/png"}],
        "animations": [{"samplers": [{"input": times, "output": moves}],
                        "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}]}],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": b.bin.len()}],
    });
    (j, b.bin)
}

fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut o = Vec::new();
    o.extend_from_slice(b"glTF");
    o.extend_from_slice(&2u32.to_le_bytes());
    o.extend_from_slice(&(total as u32).to_le_bytes());
    o.extend_from_slice(&(j.len() as u32).to_le_bytes());
    o.extend_from_slice(b"JSON");
    o.extend_from_slice(&j);
    o.extend_from_slice(&(b.len() as u32).to_le_bytes());
    o.extend_from_slice(b"BIN\0");
    o.extend_from_slice(&b);
    o
}

/// Writes the fixture as `cube.glb` and as `cube.gltf` + `cube data.bin` into `dir`.
fn write_fixtures(dir: &Path) -> (PathBuf, PathBuf) {
    let (j, bin) = fixture();
    let g = dir.join("cube.glb");
    std::fs::write(&g, glb(&j, &bin)).unwrap();
    let mut jt = j.clone();
    jt["buffers"][0]["uri"] = "cube%20data.bin".into();
    std::fs::write(dir.join("cube data.bin"), &bin).unwrap();
    let t = dir.join("cube.gltf");
    std::fs::write(&t, serde_json::to_vec_pretty(&jt).unwrap()).unwrap();
    (g, t)
}

#[test]
fn loading_welds_the_flat_cube_to_8_vertices() {
    let dir = tempfile::tempdir().unwrap();
    let (g, t) = write_fixtures(dir.path());
    for path in [&g, &t] {
        let m = io::load(path).unwrap();
        assert_eq!(m.format, Format::Gltf);
        // 8 cube corners + the other mesh's 3 vertices, not welded to the cube's.
        assert_eq!(m.num_vertices(), 11, "{}", path.display());
        assert_eq!(m.num_faces(), 13);
        let topo = Topology::new(&m);
        assert_eq!(topo.components.len(), 2);
        let cube = topo.components.iter().find(|c| c.triangles == 12).unwrap();
        assert_eq!(cube.vertices, 8);
        assert_eq!(cube.boundary_loops.len(), 0);
        assert_eq!(cube.euler, 2);
        assert!(topo.is_manifold());
        assert_eq!(topo.orientation_flips.len(), 0);
        let d = describe(path).unwrap();
        assert_eq!(
            (
                d.meshes,
                d.primitives,
                d.nodes,
                d.materials,
                d.morph_targets
            ),
            (2, 3, 2, 1, 2)
        );
        assert!(d.attributes.contains(&"_ID".to_string()));
    }
}

/// The output file's JSON and its buffers, decoded independently of the writer.
fn read_back(path: &Path) -> (gltf::Document, Value, Vec<Vec<u8>>) {
    let bytes = std::fs::read(path).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).unwrap();
    let json: Value = if bytes.starts_with(b"glTF") {
        let jlen = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        serde_json::from_slice(&bytes[20..20 + jlen]).unwrap()
    } else {
        serde_json::from_slice(&bytes).unwrap()
    };
    let mut bufs = Vec::new();
    for b in g.document.buffers() {
        match b.source() {
            gltf::buffer::Source::Bin => bufs.push(g.blob.clone().unwrap()),
            gltf::buffer::Source::Uri(u) => {
                let data = u.split_once(',').unwrap().1;
                bufs.push(
                    base64::engine::general_purpose::STANDARD
                        .decode(data)
                        .unwrap(),
                );
            }
        }
    }
    (g.document, json, bufs)
}

fn f32_attr(prim: &gltf::Primitive, name: &str, bufs: &[Vec<u8>]) -> Vec<f32> {
    let sem = gltf::Semantic::Extras(name.trim_start_matches('_').to_string());
    let acc = prim.get(&sem).unwrap();
    gltf::accessor::Iter::<f32>::new(acc, |b| Some(bufs[b.index()].as_slice()))
        .unwrap()
        .collect()
}

/// Checks an output written from the fixture with UV `uv` and corner UV indices `corner`.
fn check_output(out: &Path, uv: &[[f64; 2]], corner: &[u32], uv_set: u32) {
    let (doc, json, bufs) = read_back(out);
    let (orig_json, _) = fixture();
    let get = |b: gltf::Buffer| Some(bufs[b.index()].as_slice());
    assert_eq!(doc.nodes().count(), 2);
    assert_eq!(doc.meshes().count(), 2);
    assert_eq!(doc.materials().count(), 1);
    assert_eq!(doc.skins().count(), 1);
    assert_eq!(doc.buffers().count(), 1);
    for key in [
        "extensions",
        "extras",
        "extensionsUsed",
        "nodes",
        "materials",
        "skins",
        "animations",
        "scenes",
        "textures",
    ] {
        assert_eq!(json[key], orig_json[key], "{key}");
    }
    assert_eq!(
        json["meshes"][0]["extras"],
        orig_json["meshes"][0]["extras"]
    );
    assert_eq!(
        json["meshes"][0]["weights"],
        orig_json["meshes"][0]["weights"]
    );
    // The image's bytes and the animation's data still read the same.
    let img = doc.images().next().unwrap();
    match img.source() {
        gltf::image::Source::View { view, mime_type } => {
            assert_eq!(mime_type, "image/png");
            let b = &bufs[0][view.offset()..view.offset() + view.length()];
            assert_eq!(b, PNG);
        }
        _ => panic!("image lost its view"),
    }
    let anim = doc.animations().next().unwrap();
    let ch = anim.channels().next().unwrap();
    let r = ch.reader(get);
    let times: Vec<f32> = r.read_inputs().unwrap().collect();
    assert_eq!(times, vec![0.0, 1.0]);
    match r.read_outputs().unwrap() {
        gltf::animation::util::ReadOutputs::Translations(t) => {
            assert_eq!(
                t.collect::<Vec<_>>(),
                vec![[0.0, 0.0, 0.0], [0.0, 2.0, 0.0]]
            )
        }
        _ => panic!("translations"),
    }
    let prims = cube_prims();
    let mut face = 0usize;
    let mesh_prims: Vec<gltf::Primitive> = doc.meshes().flat_map(|m| m.primitives()).collect();
    assert_eq!(mesh_prims.len(), 3);
    for (pi, prim) in mesh_prims.iter().enumerate() {
        let orig_attrs: BTreeSet<String> = orig_json["meshes"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|m| m["primitives"].as_array().unwrap().clone())
            .nth(pi)
            .unwrap()["attributes"]
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect();
        let attrs: BTreeSet<String> = prim.attributes().map(|(s, _)| s.to_string()).collect();
        let mut want = orig_attrs.clone();
        want.insert(format!("TEXCOORD_{uv_set}"));
        assert_eq!(
            attrs, want,
            "primitive {pi}: the input's attributes and one UV set"
        );
        assert_eq!(prim.mode(), gltf::mesh::Mode::Triangles);
        let r = prim.reader(get);
        let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
        let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
        let tc: Vec<[f32; 2]> = r.read_tex_coords(uv_set).unwrap().into_f32().collect();
        assert_eq!(tc.len(), pos.len(), "one UV per output vertex");
        // POSITION's min/max hold its values.
        let pa = prim.get(&gltf::Semantic::Positions).unwrap();
        let (lo, hi) = (pa.min().unwrap(), pa.max().unwrap());
        for k in 0..3 {
            let l = pos.iter().map(|p| p[k]).fold(f32::MAX, f32::min);
            let h = pos.iter().map(|p| p[k]).fold(f32::MIN, f32::max);
            assert_eq!(lo[k].as_f64().unwrap() as f32, l);
            assert_eq!(hi[k].as_f64().unwrap() as f32, h);
        }
        // The triangles' corners carry the UVs given (glTF's v points down).
        for (t, tri) in idx.chunks(3).enumerate() {
            for k in 0..3 {
                let u = uv[corner[3 * (face + t) + k] as usize];
                assert_eq!(
                    tc[tri[k] as usize],
                    [u[0] as f32, (1.0 - u[1]) as f32],
                    "primitive {pi} triangle {t} corner {k}"
                );
            }
        }
        if pi == 2 {
            assert_eq!(idx.len(), 3);
            for (t, tri) in idx.chunks(3).enumerate() {
                for k in 0..3 {
                    assert_eq!(pos[tri[k] as usize], TRI[k], "triangle {t}");
                }
            }
            face += 1;
            continue;
        }
        let (vs, ts) = &prims[pi];
        let ids = f32_attr(prim, "_ID", &bufs);
        let normals: Vec<[f32; 3]> = r.read_normals().unwrap().collect();
        let colors: Vec<[u16; 4]> = r.read_colors(0).unwrap().into_rgba_u16().collect();
        let joints: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
        let weights: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
        let uv1: Vec<[f32; 2]> = r.read_tex_coords(1).unwrap().into_f32().collect();
        let (dp, dn, _) = r.read_morph_targets().next().unwrap();
        let dp: Vec<[f32; 3]> = dp.unwrap().collect();
        let dn: Vec<[f32; 3]> = dn.unwrap().collect();
        for i in 0..pos.len() {
            let o = &vs[ids[i] as usize];
            assert_eq!(pos[i], o.p, "vertex {i}");
            assert_eq!(normals[i], o.n);
            assert_eq!(colors[i][..3], o.color);
            assert_eq!(joints[i], o.joints.map(u16::from));
            assert_eq!(weights[i], o.weights);
            assert_eq!(uv1[i], o.uv1);
            assert_eq!(dp[i], o.dp);
            assert_eq!(dn[i], o.dn);
        }
        // Same triangles, in order, over copies of the original vertices.
        assert_eq!(idx.len(), 3 * ts.len());
        for (t, tri) in idx.chunks(3).enumerate() {
            let back: Vec<u32> = tri.iter().map(|&v| ids[v as usize] as u32).collect();
            assert_eq!(back, ts[t].to_vec(), "primitive {pi} triangle {t}");
        }
        face += ts.len();
    }
}

#[test]
fn written_gltf_and_glb_keep_everything_and_split_at_seams() {
    let dir = tempfile::tempdir().unwrap();
    let (g, t) = write_fixtures(dir.path());
    let mesh = io::load(&g).unwrap();
    // Every corner its own UV: every vertex is split.
    let nc = mesh.face_vertices.len();
    let uv: Vec<[f64; 2]> = (0..nc)
        .map(|j| [j as f64 / 64.0, 0.25 + j as f64 / 128.0])
        .collect();
    let corner: Vec<u32> = (0..nc as u32).collect();
    for (src, name) in [(&g, "a.glb"), (&g, "a.gltf"), (&t, "b.glb"), (&t, "b.gltf")] {
        let mesh = io::load(src).unwrap();
        let out = dir.path().join("out").join(name);
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        write_gltf_with_uv_corners_opts(
            &mesh,
            &uv,
            Some(&corner),
            &out,
            &WriteOptions { uv_set: 0 },
        )
        .unwrap();
        check_output(&out, &uv, &corner, 0);
        // Fully split: three output vertices per triangle.
        let (doc, _, _) = read_back(&out);
        let p0 = doc.meshes().next().unwrap().primitives().next().unwrap();
        assert_eq!(p0.get(&gltf::Semantic::Positions).unwrap().count(), 18);
    }
    // One UV per welded vertex, into set 2: no split beyond the input's own vertices.
    let uv: Vec<[f64; 2]> = (0..mesh.num_vertices())
        .map(|v| [v as f64 / 16.0, v as f64 / 32.0])
        .collect();
    let corner: Vec<u32> = mesh.face_vertices.clone();
    let out = dir.path().join("set2.glb");
    write_gltf_with_uv_corners_opts(&mesh, &uv, None, &out, &WriteOptions { uv_set: 2 }).unwrap();
    check_output(&out, &uv, &corner, 2);
    let (doc, _, _) = read_back(&out);
    let counts: Vec<usize> = doc
        .meshes()
        .flat_map(|m| m.primitives())
        .map(|p| p.get(&gltf::Semantic::Positions).unwrap().count())
        .collect();
    assert_eq!(counts, vec![12, 18, 3]);
    // The output loads again to the same welded mesh.
    let again = io::load(&out).unwrap();
    assert_eq!(again.positions, mesh.positions);
    assert_eq!(again.triangles, mesh.triangles);
}

#[test]
fn writer_refuses_a_changed_source_and_its_own_input() {
    let dir = tempfile::tempdir().unwrap();
    let (g, _) = write_fixtures(dir.path());
    let mesh = io::load(&g).unwrap();
    let uv = vec![[0.0, 0.0]; mesh.num_vertices()];
    let e = write_gltf_with_uv_corners_opts(&mesh, &uv, None, &g, &WriteOptions::default());
    assert!(matches!(e, Err(Error::Invalid(_))));
    let tri = Mesh::from_triangles(
        vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    unfold::mesh::gltf::write_gltf_with_uv_corners(&tri, &[[0.0; 2]; 3], None, &g).unwrap();
    let e = write_gltf_with_uv_corners_opts(
        &mesh,
        &uv,
        None,
        &dir.path().join("o.glb"),
        &WriteOptions::default(),
    );
    assert!(
        matches!(e, Err(Error::Invalid(ref s)) if s.contains("no longer")),
        "{e:?}"
    );
    // Wrong UV counts.
    let e = write_gltf_with_uv_corners_opts(
        &mesh,
        &uv[1..],
        None,
        &dir.path().join("o.glb"),
        &WriteOptions::default(),
    );
    assert!(matches!(e, Err(Error::Invalid(_))));
}

#[test]
fn fresh_gltf_from_a_non_gltf_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let p = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let mesh = Mesh::from_polygons(p.clone(), &[vec![0, 1, 2, 3]]).unwrap();
    let uv = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    for name in ["q.glb", "q.gltf"] {
        let out = dir.path().join(name);
        io::write_with_uv_corners(&mesh, &uv, None, &out).unwrap();
        let (doc, _, bufs) = read_back(&out);
        let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
        let r = prim.reader(|b| Some(bufs[b.index()].as_slice()));
        let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
        let tc: Vec<[f32; 2]> = r.read_tex_coords(0).unwrap().into_f32().collect();
        let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
        assert_eq!(idx.len(), 6);
        for &i in &idx {
            let i = i as usize;
            let v = p
                .iter()
                .position(|q| q.map(|x| x as f32) == pos[i])
                .unwrap();
            assert_eq!(tc[i], [uv[v][0] as f32, 1.0 - uv[v][1] as f32]);
        }
        let back = io::load(&out).unwrap();
        assert_eq!(back.num_vertices(), 4);
        assert_eq!(back.num_faces(), 2);
    }
}

#[test]
fn atlas_end_to_end_glb_to_glb() {
    let dir = tempfile::tempdir().unwrap();
    let (g, _) = write_fixtures(dir.path());
    let mesh = io::load(&g).unwrap();
    let at = atlas(&mesh, &AtlasOptions::default()).unwrap();
    let corner = at.corner_uv(&mesh);
    let out = dir.path().join("atlas.glb");
    io::write_with_uv_corners(&mesh, &at.uv, Some(&corner), &out).unwrap();
    check_output(&out, &at.uv, &corner, 0);
    let (doc, _, bufs) = read_back(&out);
    for prim in doc.meshes().flat_map(|m| m.primitives()) {
        let r = prim.reader(|b| Some(bufs[b.index()].as_slice()));
        for t in r.read_tex_coords(0).unwrap().into_f32() {
            assert!(
                (0.0..=1.0).contains(&t[0]) && (0.0..=1.0).contains(&t[1]),
                "{t:?}"
            );
        }
    }
}

fn expect_parse_err(bytes: &[u8], name: &str, needles: &[&str]) {
    match parse(bytes, Path::new(name)) {
        Err(e @ Error::Parse { .. }) => {
            let s = e.to_string();
            assert!(s.contains(name), "{s}");
            for n in needles {
                assert!(s.contains(n), "{s} lacks {n}");
            }
        }
        other => panic!("{name}: {other:?}"),
    }
}

#[test]
fn compressed_primitives_are_refused_by_name() {
    let (mut j, bin) = fixture();
    j["meshes"][0]["primitives"][1]["extensions"] =
        json!({"KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0}}});
    j["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    j["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    expect_parse_err(
        &glb(&j, &bin),
        "draco.glb",
        &["KHR_draco_mesh_compression", "meshes[0].primitives[1]"],
    );
    for ext in ["EXT_meshopt_compression", "KHR_meshopt_compression"] {
        let (mut j, bin) = fixture();
        // The view of mesh 0 primitive 0's NORMAL accessor.
        let acc = j["meshes"][0]["primitives"][0]["attributes"]["NORMAL"]
            .as_u64()
            .unwrap() as usize;
        let view = j["accessors"][acc]["bufferView"].as_u64().unwrap() as usize;
        j["bufferViews"][view]["extensions"] = json!({ext: {"buffer": 0, "byteLength": 4, "count": 1, "byteStride": 4, "mode": "ATTRIBUTES"}});
        j["extensionsRequired"] = json!([ext]);
        expect_parse_err(
            &glb(&j, &bin),
            "meshopt.glb",
            &[ext, "meshes[0].primitives[0]"],
        );
    }
    let (mut j, bin) = fixture();
    j["extensionsRequired"] = json!(["EXT_unknown_geometry"]);
    expect_parse_err(
        &glb(&j, &bin),
        "req.glb",
        &["EXT_unknown_geometry", "extensionsRequired[0]"],
    );
    // An honoured required extension is fine.
    let (mut j, bin) = fixture();
    j["extensionsRequired"] = json!(["KHR_materials_unlit"]);
    parse(&glb(&j, &bin), Path::new("ok.glb")).unwrap();
}

#[test]
fn every_truncation_of_a_glb_is_a_typed_error() {
    let (j, bin) = fixture();
    let g = glb(&j, &bin);
    for n in 0..g.len() {
        match parse(&g[..n], Path::new("t.glb")) {
            Err(Error::Parse { .. }) => {}
            other => panic!("prefix {n}: {other:?}"),
        }
    }
    parse(&g, Path::new("t.glb")).unwrap();
}

#[test]
fn garbage_and_broken_references_are_typed_errors() {
    // Pseudo-random bytes, raw and behind a GLB magic.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    for len in [0usize, 1, 7, 12, 20, 64, 1000] {
        let mut bytes: Vec<u8> = (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        assert!(parse(&bytes, Path::new("g.glb")).is_err());
        if len >= 4 {
            bytes[..4].copy_from_slice(b"glTF");
            assert!(parse(&bytes, Path::new("g.glb")).is_err());
        }
    }
    // Bad JSON: the line is given.
    match parse(
        b"{\n\"asset\": {\"version\": \"2.0\"},\n oops }",
        Path::new("bad.gltf"),
    ) {
        Err(Error::Parse { line, .. }) => assert_eq!(line, 3),
        other => panic!("{other:?}"),
    }
    let (j, bin) = fixture();
    let pos0 = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    let idx0 = j["meshes"][0]["primitives"][0]["indices"].as_u64().unwrap() as usize;
    type Edit = Box<dyn Fn(&mut Value, &mut Vec<u8>)>;
    let cases: Vec<(Edit, Vec<&str>)> = vec![
        (
            Box::new(|j, _| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 999.into()),
            vec!["meshes[0].primitives[0].attributes.POSITION", "999"],
        ),
        (
            Box::new(move |j, _| j["meshes"][0]["primitives"][0]["indices"] = 999.into()),
            vec!["meshes[0].primitives[0].indices"],
        ),
        (
            Box::new(move |j, _| j["accessors"][pos0]["count"] = 100000.into()),
            vec!["meshes[0].primitives[0].attributes.POSITION", "do not fit"],
        ),
        (
            Box::new(move |j, _| {
                let v = j["accessors"][idx0]["bufferView"].as_u64().unwrap() as usize;
                j["bufferViews"][v]["byteOffset"] = 1_000_000.into();
            }),
            vec!["bufferViews", "past the end"],
        ),
        (
            Box::new(move |j, bin| {
                let v = j["accessors"][idx0]["bufferView"].as_u64().unwrap() as usize;
                let off = j["bufferViews"][v]["byteOffset"].as_u64().unwrap() as usize;
                bin[off..off + 2].copy_from_slice(&500u16.to_le_bytes());
            }),
            vec![
                "meshes[0].primitives[0].indices",
                "vertex index 500 out of range",
                "element 0",
            ],
        ),
        (
            Box::new(move |j, bin| {
                let v = j["accessors"][pos0]["bufferView"].as_u64().unwrap() as usize;
                let off = j["bufferViews"][v]["byteOffset"].as_u64().unwrap() as usize;
                bin[off + 16..off + 20].copy_from_slice(&f32::NAN.to_le_bytes());
            }),
            vec!["POSITION", "element 1", "NaN"],
        ),
        (
            Box::new(|j, _| j["buffers"][0]["byteLength"] = 10_000_000u64.into()),
            vec!["buffers[0]", "byteLength"],
        ),
    ];
    for (i, (edit, needles)) in cases.iter().enumerate() {
        let (mut j, mut b) = (j.clone(), bin.clone());
        edit(&mut j, &mut b);
        let name = format!("case{i}.glb");
        expect_parse_err(&glb(&j, &b), &name, needles);
    }
    // A count of 2^64 - 1 is refused by the planned memory before anything is read.
    let mut jc = j.clone();
    jc["accessors"][0]["count"] = u64::MAX.into();
    match parse(&glb(&jc, &bin), Path::new("count.glb")) {
        Err(e @ Error::Limit { .. }) => assert!(e.to_string().contains("count.glb"), "{e}"),
        other => panic!("{other:?}"),
    }
    // Missing external buffer file.
    let dir = tempfile::tempdir().unwrap();
    let mut jt = j.clone();
    jt["buffers"][0]["uri"] = "nowhere.bin".into();
    let p = dir.path().join("m.gltf");
    std::fs::write(&p, serde_json::to_vec(&jt).unwrap()).unwrap();
    match io::load(&p) {
        Err(e @ Error::Confined { .. }) => {
            let s = e.to_string();
            assert!(
                s.contains("nowhere.bin") && s.contains("does not exist"),
                "{s}"
            );
        }
        other => panic!("{other:?}"),
    }
    // No BIN chunk for a buffer without uri.
    let mut g = glb(&j, &[]);
    let total = 12 + 8 + u32::from_le_bytes(g[12..16].try_into().unwrap()) as usize;
    g.truncate(total);
    g[8..12].copy_from_slice(&(total as u32).to_le_bytes());
    expect_parse_err(&g, "nobin.glb", &["buffers[0]", "missing buffer"]);
}

/// `unfold metrics --atlas --json` of `p`.
fn atlas_quality(p: &Path) -> Value {
    let o = assert_cmd::Command::cargo_bin("unfold")
        .unwrap()
        .args(["metrics", "--atlas", "--json"])
        .arg(p)
        .assert()
        .success();
    serde_json::from_slice(&o.get_output().stdout).unwrap()
}

#[test]
fn an_atlas_written_as_gltf_reads_back_with_the_objs_uvs_and_quality() {
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bff_spothead.obj");
    let mesh = io::load(&src).unwrap();
    let at = atlas(&mesh, &AtlasOptions::default()).unwrap();
    let corner = at.corner_uv(&mesh);
    let outs = ["a.obj", "a.glb", "a.gltf"].map(|n| dir.path().join(n));
    for out in &outs {
        io::write_with_uv_corners(&mesh, &at.uv, Some(&corner), out).unwrap();
    }
    let q = outs.each_ref().map(|p| atlas_quality(p));
    assert!(q[0]["charts"].as_u64().unwrap() > 1, "{}", q[0]);
    for g in &q[1..] {
        assert_eq!(g["charts"], q[0]["charts"]);
        assert_eq!(g["flipped"], 0);
        let (eg, eo) = (
            g["efficiency"].as_f64().unwrap(),
            q[0]["efficiency"].as_f64().unwrap(),
        );
        // glTF stores the UVs as f32 (the OBJ as shortest round-trip f64 decimals).
        assert!((eg - eo).abs() < 1e-6 && eo > 0.3, "{eg} {eo}");
    }
    // Per corner, the UV read back is the atlas's, to f32 precision (a triangle-only OBJ
    // is written as one primitive with its faces in order).
    let distinct: BTreeSet<u32> = corner.iter().copied().collect();
    for out in &outs[1..] {
        let back = io::load(out).unwrap();
        let uvm = io::load_uv_mesh(&back).unwrap();
        assert_eq!(uvm.mesh.format, Format::Memory);
        assert_eq!(uvm.mesh.source.as_deref(), Some(out.as_path()));
        assert_eq!(uvm.mesh.num_faces(), mesh.num_faces());
        assert_eq!(uvm.mesh.num_vertices(), distinct.len());
        assert_eq!(uvm.xref.len(), uvm.mesh.num_vertices());
        for (v, &o) in uvm.xref.iter().enumerate() {
            assert!(v >= back.num_vertices() || o as usize == v);
            assert_eq!(uvm.mesh.positions[v], back.positions[o as usize]);
        }
        for (j, &c) in corner.iter().enumerate() {
            let (v, w) = (uvm.mesh.face_vertices[j], mesh.face_vertices[j]);
            assert_eq!(uvm.xref[v as usize], back.face_vertices[j]);
            let (p, q) = (uvm.mesh.positions[v as usize], mesh.positions[w as usize]);
            assert_eq!(p, q.map(|x| x as f32 as f64), "corner {j}");
            let (a, b) = (uvm.uv[v as usize], at.uv[c as usize]);
            assert!(
                (a[0] - b[0]).abs() <= 1e-7 && (a[1] - b[1]).abs() <= 1e-7,
                "corner {j}: {a:?} read, {b:?} written"
            );
        }
    }
}

#[test]
fn reading_uvs_of_a_gltf_without_texcoord_0_names_the_primitive() {
    let dir = tempfile::tempdir().unwrap();
    // The fixture's primitives carry TEXCOORD_1 only.
    let (g, b) = write_fixtures(dir.path());
    for p in [g, b] {
        let mesh = io::load(&p).unwrap();
        match io::load_uv_mesh(&mesh) {
            Err(e @ Error::Parse { .. }) => {
                let s = e.to_string();
                assert!(s.contains(&*p.to_string_lossy()), "{s}");
                assert!(s.contains("meshes[0].primitives[0]"), "{s}");
                assert!(s.contains("TEXCOORD_0"), "{s}");
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn primitives_of_different_materials_never_share_an_atlas_chart() {
    let (mut j, bin) = fixture();
    // The cube's second primitive loses its material: the two halves now differ.
    j["meshes"][0]["primitives"][1]
        .as_object_mut()
        .unwrap()
        .remove("material");
    let m = parse(&glb(&j, &bin), Path::new("two.glb")).unwrap();
    assert_eq!(m.face_material.len(), m.num_faces());
    assert!(m.face_material.contains(&0) && m.face_material.contains(&1));
    let a = atlas(&m, &AtlasOptions::default()).unwrap();
    let mut chart_mat = std::collections::HashMap::new();
    for (t, &c) in a.triangle_chart.iter().enumerate() {
        let mat = m.face_material[m.tri_face[t] as usize];
        assert_eq!(*chart_mat.entry(c).or_insert(mat), mat, "chart {c}");
    }
    assert!(a.repair.material_seams > 0, "{:?}", a.repair);
}
