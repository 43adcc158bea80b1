//! What a glTF's JSON plans to allocate, read from the JSON alone before anything else: a
//! compact parse (accessor counts and types, primitive references) that costs a few dozen bytes
//! per accessor, so a file that is refused never becomes a JSON tree.
//!
//! Imports nothing of the crate.

use serde::Deserialize;

/// Copies of an accessor's bytes a load and write may hold at once: the dense read, the welded
/// or split vertices, the output buffer and its GLB or base64 encoding.
pub(super) const PLAN_FACTOR: u64 = 4;

#[derive(Deserialize, Default)]
#[serde(default)]
struct Root {
    accessors: Vec<Accessor>,
    meshes: Vec<Mesh>,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct Accessor {
    count: u64,
    #[serde(rename = "type")]
    ty: Option<String>,
    #[serde(rename = "componentType")]
    component_type: u64,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct Mesh {
    primitives: Vec<Primitive>,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct Primitive {
    #[serde(deserialize_with = "map_values")]
    attributes: Vec<u64>,
    indices: Option<u64>,
    mode: Option<u64>,
    #[serde(deserialize_with = "target_values")]
    targets: Vec<u64>,
}

/// The values of a JSON object of accessor indices (`{"POSITION": 0, …}`), keys dropped.
fn map_values<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<u64>, D::Error> {
    struct V;
    impl<'de> serde::de::Visitor<'de> for V {
        type Value = Vec<u64>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object of accessor indices")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Vec<u64>, A::Error> {
            let mut out = Vec::new();
            while let Some((_, v)) = a.next_entry::<serde::de::IgnoredAny, u64>()? {
                out.push(v);
            }
            Ok(out)
        }
    }
    d.deserialize_map(V)
}

/// Every accessor index of a `targets` array of such objects, flattened.
fn target_values<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<u64>, D::Error> {
    struct Target(Vec<u64>);
    impl<'de> Deserialize<'de> for Target {
        fn deserialize<D2: serde::Deserializer<'de>>(d: D2) -> Result<Self, D2::Error> {
            map_values(d).map(Target)
        }
    }
    struct V;
    impl<'de> serde::de::Visitor<'de> for V {
        type Value = Vec<u64>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an array of morph targets")
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Vec<u64>, A::Error> {
            let mut out = Vec::new();
            while let Some(Target(t)) = a.next_element()? {
                out.extend(t);
            }
            Ok(out)
        }
    }
    d.deserialize_seq(V)
}

/// Faces and bytes the primitives of glTF JSON `json` plan for: faces of its triangle
/// primitives (indices, else vertices: `n / 3`, strips and fans `n - 2`), and every accessor
/// a primitive names (attributes, morph-target attributes, indices) counted once per use,
/// `count × element size`, times [`PLAN_FACTOR`]: accessors shared by many primitives or
/// targets count each time, as the weld and the writer copy them each time.
///
/// JSON this parse cannot read (a wrong type somewhere) plans nothing: the full parse that
/// follows refuses it, before any buffer is read.
pub(super) fn plan(json: &[u8]) -> (u64, u64) {
    let Ok(root) = serde_json::from_slice::<Root>(json) else {
        return (0, 0);
    };
    let of = |i: u64| -> (u64, u64) {
        let Some(a) = usize::try_from(i).ok().and_then(|i| root.accessors.get(i)) else {
            return (0, 0);
        };
        let comps = match a.ty.as_deref() {
            Some("SCALAR") => 1,
            Some("VEC2") => 2,
            Some("VEC3") => 3,
            Some("VEC4") | Some("MAT2") => 4,
            Some("MAT3") => 9,
            _ => 16,
        };
        let size = match a.component_type {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            _ => 4,
        };
        (a.count, a.count.saturating_mul(comps * size))
    };
    let (mut faces, mut bytes) = (0u64, 0u64);
    for m in &root.meshes {
        for p in &m.primitives {
            let (nidx, ib) = p.indices.map_or((0, 0), of);
            bytes = (p.attributes.iter().chain(&p.targets))
                .fold(bytes.saturating_add(ib), |b, &a| b.saturating_add(of(a).1));
            // POSITION is not known by name here: the largest attribute count stands for it.
            let nvert = p.attributes.iter().map(|&a| of(a).0).max().unwrap_or(0);
            let n = if p.indices.is_some() { nidx } else { nvert };
            faces = faces.saturating_add(match p.mode {
                None | Some(4) => n / 3,
                Some(5 | 6) => n.saturating_sub(2),
                _ => 0,
            });
        }
    }
    (faces, bytes.saturating_mul(PLAN_FACTOR))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_accessors_and_targets_count_once_per_use() {
        let j = br#"{"accessors": [
              {"count": 300, "type": "VEC3", "componentType": 5126},
              {"count": 30, "type": "SCALAR", "componentType": 5123}],
            "meshes": [{"primitives": [
              {"attributes": {"POSITION": 0, "NORMAL": 0}, "indices": 1,
               "targets": [{"POSITION": 0}, {"POSITION": 0}]},
              {"attributes": {"POSITION": 0}, "mode": 5},
              {"attributes": {"POSITION": 0}, "mode": 1}]}]}"#;
        let (faces, bytes) = plan(j);
        // 30 indices → 10 triangles; a strip of 300 → 298; lines none.
        assert_eq!(faces, 10 + 298);
        // Six uses of 3600 bytes and 60 bytes of indices.
        assert_eq!(bytes, (6 * 3600 + 60) * PLAN_FACTOR);
        // Unreadable JSON plans nothing (the full parse refuses it).
        assert_eq!(plan(b"{\"accessors\": 3}"), (0, 0));
        assert_eq!(plan(b"not json"), (0, 0));
    }
}
