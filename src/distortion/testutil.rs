//! Test helpers shared by the distortion tests: deterministic randomness, 2x2 matrix
//! arithmetic, a jittered grid mesh.
//!
//! Imports nothing above `mesh::`.

use crate::mesh::Mesh;

type M2 = [[f64; 2]; 2];

/// SplitMix64: small, deterministic test randomness.
pub(super) struct Rng(pub(super) u64);
impl Rng {
    pub(super) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub(super) fn f(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [-1, 1).
    pub(super) fn s(&mut self) -> f64 {
        2.0 * self.f() - 1.0
    }
    pub(super) fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

pub(super) fn mul(a: M2, b: M2) -> M2 {
    let mut c = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    c
}
pub(super) fn transpose(a: M2) -> M2 {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}
pub(super) fn frob(a: M2) -> f64 {
    (a[0][0].powi(2) + a[0][1].powi(2) + a[1][0].powi(2) + a[1][1].powi(2)).sqrt()
}
pub(super) fn diff(a: M2, b: M2) -> M2 {
    [
        [a[0][0] - b[0][0], a[0][1] - b[0][1]],
        [a[1][0] - b[1][0], a[1][1] - b[1][1]],
    ]
}

/// A k×k grid of unit-spaced squares in the plane z = 0 with jittered interior vertices.
pub(super) fn grid(k: usize, jitter: f64, rng: &mut Rng) -> Mesh {
    let mut p = Vec::new();
    for j in 0..=k {
        for i in 0..=k {
            let inner = i > 0 && j > 0 && i < k && j < k;
            let (dx, dy) = if inner {
                (jitter * rng.s(), jitter * rng.s())
            } else {
                (0.0, 0.0)
            };
            p.push([i as f64 + dx, j as f64 + dy, 0.0]);
        }
    }
    let mut it = p.into_iter();
    grid_with(k, |_, _| it.next().unwrap_or([0.0; 3]))
}

/// A k×k grid of squares split along one diagonal, vertex `(i, j)` (row by row) at
/// `lift(i, j)`.
pub(crate) fn grid_with(k: usize, mut lift: impl FnMut(f64, f64) -> [f64; 3]) -> Mesh {
    let mut p = Vec::new();
    for j in 0..=k {
        for i in 0..=k {
            p.push(lift(i as f64, j as f64));
        }
    }
    let id = |i: usize, j: usize| (j * (k + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..k {
        for i in 0..k {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_triangles(p, t).unwrap()
}

pub(super) fn xy(mesh: &Mesh) -> Vec<[f64; 2]> {
    mesh.positions.iter().map(|p| [p[0], p[1]]).collect()
}
