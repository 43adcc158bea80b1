//! glTF writing: the input's JSON edited (new accessors split at UV seams, one buffer), or a
//! fresh asset, and the GLB container (see the `gltf` module doc).
//!
//! Imports only `gltf::read` beside it, `crate::error` and `crate::mesh` types.

use super::read::{
    Asset, CHUNK_BIN, CHUNK_JSON, Dense, MAX_IMAGE, Welded, err, is_remote_or_missing, uri_bytes,
};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use ::gltf::json;
use json::accessor::ComponentType;
use serde_json::{Map, Value, json as js};
use std::collections::HashMap;

/// Options of the glTF writer.
#[derive(Debug, Clone, Copy, Default)]
pub struct WriteOptions {
    /// The UV set written: `TEXCOORD_<uv_set>` (replaced if present).
    pub uv_set: u32,
}

/// The output JSON and its one binary buffer, being built.
struct Out {
    json: Value,
    buf: Vec<u8>,
}

impl Out {
    fn pad(&mut self) {
        while !self.buf.len().is_multiple_of(4) {
            self.buf.push(0);
        }
    }
    fn push(&mut self, key: &str, v: Value) -> usize {
        if !self.json[key].is_array() {
            self.json[key] = Value::Array(Vec::new());
        }
        match self.json[key].as_array_mut() {
            Some(a) => {
                a.push(v);
                a.len() - 1
            }
            None => 0,
        }
    }
    /// Appends `elems` (each `elem` bytes) as a 4-byte aligned buffer view; vertex data gets a
    /// stride rounded up to 4 as the spec asks.
    fn view(&mut self, elems: &[&[u8]], elem: usize, target: Option<u32>) -> usize {
        self.pad();
        let start = self.buf.len();
        let stride = if target == Some(34962) {
            elem.div_ceil(4) * 4
        } else {
            elem
        };
        for e in elems {
            self.buf.extend_from_slice(e);
            self.buf.extend(std::iter::repeat_n(0, stride - e.len()));
        }
        let mut v = js!({"buffer": 0, "byteOffset": start, "byteLength": self.buf.len() - start});
        if let Some(t) = target {
            v["target"] = t.into();
        }
        if stride != elem {
            v["byteStride"] = stride.into();
        }
        self.push("bufferViews", v)
    }
}

fn comp_value(comp: ComponentType, x: f64) -> Value {
    if comp == ComponentType::F32 {
        Value::from(x)
    } else {
        Value::from(x as i64)
    }
}

/// A new accessor holding `orig`'s elements `pick`, like `template` (its JSON), min/max
/// recomputed where it had them.
fn gathered(out: &mut Out, d: &Dense, template: &Value, pick: &[u32], here: &str) -> Result<usize> {
    let mut elems = Vec::with_capacity(pick.len());
    for &v in pick {
        elems.push(
            d.element(v as usize)
                .ok_or_else(|| Error::Invalid(format!("{here}: element {v} missing")))?,
        );
    }
    let view = out.view(&elems, d.elem(), Some(34962));
    let mut a = match template {
        Value::Object(m) => m.clone(),
        _ => Map::new(),
    };
    a.remove("sparse");
    a.remove("byteOffset");
    a.insert("bufferView".into(), view.into());
    a.insert("count".into(), pick.len().into());
    for (key, better) in [("min", f64::min as fn(f64, f64) -> f64), ("max", f64::max)] {
        if a.contains_key(key) {
            let mut m = vec![None::<f64>; d.comps];
            for &v in pick {
                for (c, slot) in m.iter_mut().enumerate() {
                    let x = d.raw(v as usize, c).unwrap_or(0.0);
                    *slot = Some(slot.map_or(x, |s| better(s, x)));
                }
            }
            let vals: Vec<Value> = m
                .into_iter()
                .map(|x| comp_value(d.comp, x.unwrap_or(0.0)))
                .collect();
            a.insert(key.into(), Value::Array(vals));
        }
    }
    Ok(out.push("accessors", Value::Object(a)))
}

fn uv_accessor(out: &mut Out, uv: &[[f64; 2]], pick: &[u32]) -> Result<usize> {
    let mut bytes = Vec::with_capacity(pick.len());
    for &t in pick {
        let p = uv
            .get(t as usize)
            .ok_or_else(|| Error::Invalid(format!("UV {t} missing")))?;
        let mut b = [0u8; 8];
        b[..4].copy_from_slice(&(p[0] as f32).to_le_bytes());
        b[4..].copy_from_slice(&((1.0 - p[1]) as f32).to_le_bytes());
        bytes.push(b);
    }
    let elems: Vec<&[u8]> = bytes.iter().map(|b| b.as_slice()).collect();
    let view = out.view(&elems, 8, Some(34962));
    Ok(out.push(
        "accessors",
        js!({"bufferView": view, "componentType": 5126, "count": pick.len(), "type": "VEC2"}),
    ))
}

fn index_accessor(out: &mut Out, idx: &[u32], vertices: usize) -> usize {
    let small = vertices < 65535;
    let bytes: Vec<u8> = if small {
        idx.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect()
    } else {
        idx.iter().flat_map(|&i| i.to_le_bytes()).collect()
    };
    let elem = if small { 2 } else { 4 };
    let elems: Vec<&[u8]> = bytes.chunks_exact(elem).collect();
    let view = out.view(&elems, elem, Some(34963));
    out.push(
        "accessors",
        js!({"bufferView": view, "componentType": if small { 5123 } else { 5125 },
             "count": idx.len(), "type": "SCALAR"}),
    )
}

/// UV index of polygon corner `j` of a mesh whose vertex there is `v`.
fn uv_of(corner: Option<&[u32]>, j: usize, v: u32) -> Result<u32> {
    match corner {
        None => Ok(v),
        Some(c) => c
            .get(j)
            .copied()
            .ok_or_else(|| Error::Invalid(format!("corner {j} has no UV"))),
    }
}

/// The source asset's JSON and buffers with the UVs written in (see the module doc).
pub(super) fn edit(
    asset: &Asset,
    w: &Welded,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    opts: &WriteOptions,
) -> Result<(Value, Vec<u8>)> {
    let path = &asset.path;
    let mut out = Out {
        json: asset.value.clone(),
        buf: Vec::new(),
    };
    // All buffers into one; views keep their indices.
    let mut base = Vec::with_capacity(asset.buffers.len());
    for b in &asset.buffers {
        out.pad();
        base.push(out.buf.len());
        out.buf.extend_from_slice(b);
    }
    if let Some(views) = out
        .json
        .get_mut("bufferViews")
        .and_then(Value::as_array_mut)
    {
        for v in views.iter_mut() {
            let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
            let off = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
            v["buffer"] = 0.into();
            v["byteOffset"] = (off + base.get(b).copied().unwrap_or(0)).into();
        }
    }
    let buffer0 = out.json.pointer("/buffers/0").cloned();
    // External images into the buffer.
    let nimages = out
        .json
        .get("images")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    for i in 0..nimages {
        let Some(uri) = out.json["images"][i].get("uri").and_then(Value::as_str) else {
            continue;
        };
        if uri.starts_with("data:") {
            continue;
        }
        // An image that is remote, missing or too large keeps its URI; one that may not be
        // read (outside the folder) is an error.
        let what = format!("images[{i}]");
        let max = MAX_IMAGE.min(asset.opts.limits.max_file_bytes);
        let bytes = match uri_bytes(uri, path, &what, max.saturating_add(1), &asset.opts) {
            Ok(b) if b.len() as u64 <= max => b,
            Ok(_) => continue,
            Err(e @ Error::Confined { .. }) if !is_remote_or_missing(&e) => return Err(e),
            Err(_) => continue,
        };
        let mime = if bytes.starts_with(b"\x89PNG") {
            "image/png"
        } else if bytes.starts_with(b"\xff\xd8\xff") {
            "image/jpeg"
        } else if bytes.get(8..12) == Some(b"WEBP".as_slice()) {
            "image/webp"
        } else if bytes.starts_with(b"\xabKTX 20") {
            "image/ktx2"
        } else {
            // Unknown kind: keep the URI.
            continue;
        };
        let view = out.view(&[&bytes], bytes.len(), None);
        let img = &mut out.json["images"][i];
        if let Some(o) = img.as_object_mut() {
            o.remove("uri");
            o.insert("bufferView".into(), view.into());
            o.insert("mimeType".into(), mime.into());
        }
    }
    let texcoord = format!("TEXCOORD_{}", opts.uv_set);
    for p in &w.prims {
        let here = format!("meshes[{}].primitives[{}]", p.mesh, p.prim);
        // Output vertices: (original vertex, UV index) pairs in order of first use.
        let mut map: HashMap<(u32, u32), u32> = HashMap::new();
        let mut pick = Vec::new();
        let mut tpick = Vec::new();
        let mut idx = Vec::with_capacity(3 * p.faces.len());
        for j in 3 * p.faces.start..3 * p.faces.end {
            let v = w.orig[j];
            let t = uv_of(corner, j, w.mesh.face_vertices[j])?;
            let id = *map.entry((v, t)).or_insert_with(|| {
                pick.push(v);
                tpick.push(t);
                (pick.len() - 1) as u32
            });
            idx.push(id);
        }
        let pointer = format!("/meshes/{}/primitives/{}", p.mesh, p.prim);
        let prim = asset
            .value
            .pointer(&pointer)
            .cloned()
            .ok_or_else(|| err(path, format!("{here}: missing")))?;
        let mut new_prim = prim.clone();
        // An attribute or morph-target accessor `a`, one element per original vertex, gathered
        // for the output's vertices: the new accessor's index.
        let carry = |out: &mut Out, a: &Value, what: &str| {
            let ai = a.as_u64().unwrap_or(u64::MAX) as usize;
            let d = asset.accessor(ai, what)?;
            if d.count != p.vertices {
                return Err(err(
                    path,
                    format!(
                        "{what} (accessors[{ai}]): {} elements, POSITION has {}",
                        d.count, p.vertices
                    ),
                ));
            }
            gathered(out, &d, &asset.value["accessors"][ai], &pick, what)
        };
        let attrs = prim
            .get("attributes")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        for (name, a) in &attrs {
            if *name == texcoord {
                continue;
            }
            let what = format!("{here}.attributes.{name}");
            new_prim["attributes"][name] = carry(&mut out, a, &what)?.into();
        }
        let ta = uv_accessor(&mut out, uv, &tpick)?;
        new_prim["attributes"][&texcoord] = ta.into();
        if let Some(targets) = prim.get("targets").and_then(Value::as_array) {
            for (k, target) in targets.iter().enumerate() {
                let Some(tm) = target.as_object() else {
                    continue;
                };
                for (name, a) in tm {
                    let what = format!("{here}.targets[{k}].{name}");
                    new_prim["targets"][k][name] = carry(&mut out, a, &what)?.into();
                }
            }
        }
        let ia = index_accessor(&mut out, &idx, pick.len());
        new_prim["indices"] = ia.into();
        new_prim["mode"] = 4.into();
        if let Some(slot) = out.json.pointer_mut(&pointer) {
            *slot = new_prim;
        }
    }
    let mut b = Map::new();
    if let Some(Value::Object(b0)) = buffer0 {
        for k in ["name", "extras"] {
            if let Some(v) = b0.get(k) {
                b.insert(k.into(), v.clone());
            }
        }
    }
    set_buffer(&mut out, b);
    Ok((out.json, out.buf))
}

/// Makes `out.buf` the one buffer (none if empty).
fn set_buffer(out: &mut Out, mut b: Map<String, Value>) {
    out.pad();
    if let Some(o) = out.json.as_object_mut() {
        if out.buf.is_empty() {
            o.remove("buffers");
        } else {
            b.insert("byteLength".into(), out.buf.len().into());
            o.insert("buffers".into(), Value::Array(vec![Value::Object(b)]));
        }
    }
}

/// A minimal glTF of a mesh not read from glTF: one node, one primitive.
pub(super) fn fresh(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    opts: &WriteOptions,
) -> Result<(Value, Vec<u8>)> {
    let mut map: HashMap<(u32, u32), u32> = HashMap::new();
    let mut pick = Vec::new();
    let mut tpick = Vec::new();
    let mut idx = Vec::with_capacity(3 * mesh.num_triangles());
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            let j = mesh.triangle_corner(t, k).ok_or_else(|| {
                Error::Invalid(format!("triangle {t}: corner {k} not in its face"))
            })?;
            let tt = uv_of(corner, j, v)?;
            let id = *map.entry((v, tt)).or_insert_with(|| {
                pick.push(v);
                tpick.push(tt);
                (pick.len() - 1) as u32
            });
            idx.push(id);
        }
    }
    let mut out = Out {
        json: js!({
            "asset": {"version": "2.0", "generator": "unfold"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
        }),
        buf: Vec::new(),
    };
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    let mut pos = Vec::with_capacity(pick.len());
    for &v in &pick {
        let p = mesh
            .positions
            .get(v as usize)
            .ok_or_else(|| Error::Invalid(format!("vertex {v} missing")))?;
        let mut b = [0u8; 12];
        for k in 0..3 {
            let x = p[k] as f32;
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
            b[4 * k..4 * k + 4].copy_from_slice(&x.to_le_bytes());
        }
        pos.push(b);
    }
    let elems: Vec<&[u8]> = pos.iter().map(|b| b.as_slice()).collect();
    let pv = out.view(&elems, 12, Some(34962));
    let pa = out.push(
        "accessors",
        js!({"bufferView": pv, "componentType": 5126, "count": pick.len(), "type": "VEC3",
             "min": lo.map(f64::from), "max": hi.map(f64::from)}),
    );
    let ta = uv_accessor(&mut out, uv, &tpick)?;
    let ia = index_accessor(&mut out, &idx, pick.len());
    let mut attrs = Map::new();
    attrs.insert("POSITION".into(), pa.into());
    attrs.insert(format!("TEXCOORD_{}", opts.uv_set), ta.into());
    out.json["meshes"] = js!([{"primitives": [{"attributes": attrs, "indices": ia, "mode": 4}]}]);
    set_buffer(&mut out, Map::new());
    Ok((out.json, out.buf))
}

/// A GLB file: header, JSON chunk (space-padded), BIN chunk (zero-padded) if any.
pub(super) fn glb_bytes(json: &Value, bin: &[u8]) -> Result<Vec<u8>> {
    let mut j = serde_json::to_vec(json).map_err(|e| Error::Invalid(e.to_string()))?;
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let binpad = bin.len().div_ceil(4) * 4;
    let total = 12 + 8 + j.len() + if bin.is_empty() { 0 } else { 8 + binpad };
    let t32 = u32::try_from(total)
        .map_err(|_| Error::Invalid(format!("GLB output of {total} bytes exceeds 4 GiB")))?;
    let mut o = Vec::with_capacity(total);
    o.extend_from_slice(b"glTF");
    o.extend_from_slice(&2u32.to_le_bytes());
    o.extend_from_slice(&t32.to_le_bytes());
    o.extend_from_slice(&(j.len() as u32).to_le_bytes());
    o.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    o.extend_from_slice(&j);
    if !bin.is_empty() {
        o.extend_from_slice(&(binpad as u32).to_le_bytes());
        o.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        o.extend_from_slice(bin);
        o.resize(total, 0);
    }
    Ok(o)
}
