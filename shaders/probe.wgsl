// The device figures of the cost model (gpu::probe): `touch`, one invocation that adds one to
// the word the previous dispatch wrote (dependent launches: the per-dispatch cost), and
// `triad`, y = a x + y over large arrays (streaming bandwidth: 32 bytes read and 16 written
// an invocation).
//
// CPU mirror: gpu::probe::mirror_triad and gpu::probe::mirror_touch.

struct Params {
    n: u32,
    row_stride: u32,
    a: f32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> x: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> y: array<vec4<f32>>;

@compute @workgroup_size(256)
fn triad(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x + gid.y * params.row_stride;
    if (i >= params.n) {
        return;
    }
    y[i] = params.a * x[i] + y[i];
}

@compute @workgroup_size(256)
fn touch(@builtin(local_invocation_index) lid: u32) {
    if (lid == 0u) {
        y[0] = y[0] + vec4<f32>(1.0);
    }
}
