// The coarse tail of the multigrid V-cycle in one dispatch of one workgroup: every step of the
// levels with at most gpu::vcycle_tail::TAIL_ROWS unknowns (sweeps, residual, restriction,
// the coarsest level's dense inverse, prolongation), in plan order, a barrier between steps.
// The steps are a table; their matrices are one compressed-row array (each step's row
// pointers at its `rows`, absolute into `col`/`val`; the dense inverse at `rows` in `val`),
// their vectors ranges of `pool`. Each row is summed as vcycle.wgsl sums it, so the tail
// computes what the per-step dispatches compute, without their launches.
//
// CPU mirror: gpu::vcycle_tail::mirror (and gpu::vcycle::mirror_step, row for row).

struct Params {
    steps: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct Step {
    // 0 sweep, 1 sweep from zero, 2 two sweeps from zero, 3 residual, 4 restriction,
    // 5 prolongation, 6 dense coarse inverse.
    kind: u32,
    // Output rows.
    n: u32,
    // Where the step's row pointers (or its dense inverse) start.
    rows: u32,
    // Where its level's ω / a_ii start in `wdinv`.
    wd: u32,
    // Where its vectors start in `pool`.
    x: u32,
    b: u32,
    out: u32,
    // Columns of the dense inverse.
    cols: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> steps: array<Step>;
@group(0) @binding(2) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(3) var<storage, read> col: array<u32>;
@group(0) @binding(4) var<storage, read> val: array<f32>;
@group(0) @binding(5) var<storage, read> wdinv: array<f32>;
@group(0) @binding(6) var<storage, read_write> pool: array<vec2<f32>>;

const WG: u32 = 256u;

// Σ_e val[e] x[col[e]] over row i of step s, in stored order.
fn row_dot(s: Step, i: u32) -> vec2<f32> {
    var acc = vec2<f32>(0.0, 0.0);
    for (var e = row_ptr[s.rows + i]; e < row_ptr[s.rows + i + 1u]; e++) {
        acc += val[e] * pool[s.x + col[e]];
    }
    return acc;
}

fn row_value(s: Step, i: u32) -> vec2<f32> {
    switch s.kind {
        case 0u: {
            return pool[s.x + i] + wdinv[s.wd + i] * (pool[s.b + i] - row_dot(s, i));
        }
        case 1u: {
            return wdinv[s.wd + i] * pool[s.b + i];
        }
        case 2u: {
            var acc = vec2<f32>(0.0, 0.0);
            for (var e = row_ptr[s.rows + i]; e < row_ptr[s.rows + i + 1u]; e++) {
                let j = col[e];
                acc += val[e] * (wdinv[s.wd + j] * pool[s.b + j]);
            }
            let xi = wdinv[s.wd + i] * pool[s.b + i];
            return xi + wdinv[s.wd + i] * (pool[s.b + i] - acc);
        }
        case 3u: {
            return pool[s.b + i] - row_dot(s, i);
        }
        case 4u: {
            return row_dot(s, i);
        }
        case 5u: {
            return pool[s.b + i] + row_dot(s, i);
        }
        default: {
            var acc = vec2<f32>(0.0, 0.0);
            for (var j = 0u; j < s.cols; j++) {
                acc += val[s.rows + i * s.cols + j] * pool[s.x + j];
            }
            return acc;
        }
    }
}

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    for (var k = 0u; k < params.steps; k++) {
        let s = steps[k];
        for (var i = lid; i < s.n; i += WG) {
            pool[s.out + i] = row_value(s, i);
        }
        storageBarrier();
        workgroupBarrier();
    }
}
