// Jacobi-preconditioned conjugate gradient (Hestenes and Stiefel 1952) for the ARAP global
// step, u and v solved together as vec2<f32> with separate scalars per column. It solves for
// the correction x = d of the fixed-point solution (residual.wgsl: r = b - A u, then u += d
// after each round), starting from d = 0: iterative refinement, warm-started by u. The scalars live
// in the `mail` buffer and never leave the GPU during the iteration: the host records K
// iterations per submit and reads the mail back once; once the status says done, the rest of
// them are dispatched with no workgroups (gpu::gate). Reductions are deterministic: a fixed
// tree inside each 256-wide workgroup, then one workgroup sums the partials in a fixed order.
//
// One iteration: spmv (ap = A p, spmv.wgsl), dot_pap, reduce_pap, update_xr, reduce_rz,
// update_p; spmv and dot_pap are one dispatch (spmv_dot_pap) where the matrix binds whole. Start: residual.wgsl (r = b - A x in difference form, and its rounding scale S,
// written into `ap`), dot_bb, reduce_bb, init_residual, reduce_init; a restart from the true
// residual repeats residual, init_residual, reduce_init.
// Stops when, for both columns c, |r_c|^2 <= tol2 |b_c|^2 or the residual is at the rounding
// floor of its evaluation, |r_c| <= eta |S_c| (S_i = sum of the magnitudes of the terms of r_i),
// or after max_iter iterations.
//
// With the multigrid preconditioner (flexible CG, Polak-Ribiere beta, since an f32 V-cycle is
// not exactly symmetric; Notay 2000), z = M^-1 r is written by vcycle.wgsl between the
// entries `*_flexible`: one iteration is spmv, dot_pap, reduce_pap, update_xr_flexible
// (partials of r_new.z_old, r_new.r_new), reduce_rr, the V-cycle, dot_rz, reduce_rz_flexible,
// update_p_flexible (beta = (r_new.z_new - r_new.z_old) / r_old.z_old); the start and restarts
// run the V-cycle on the true residual, then init_flexible and reduce_init.
//
// CPU mirror: gpu::pcg::mirror.

struct Params {
    n: u32,
    row_stride: u32,
    n_partials: u32,
    max_iter: u32,
}

struct Mail {
    rz: vec2<f32>,
    rz_new: vec2<f32>,
    pap: vec2<f32>,
    rr: vec2<f32>,
    bb: vec2<f32>,
    tol2: f32,
    done: u32,
    iters: u32,
    _pad0: u32,
    ss: vec2<f32>,
    eta2: f32,
    _pad1: u32,
    // Flexible CG: r_new . z_old, the Polak-Ribiere correction of beta.
    rz_mix: vec2<f32>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> b: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read_write> x: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read_write> r: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> p: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read_write> ap: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> z: array<vec2<f32>>;
@group(0) @binding(7) var<storage, read> inv_diag: array<f32>;
@group(0) @binding(8) var<storage, read_write> partials: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> mail: Mail;
// Indirect dispatch arguments of the iteration's kernels (gpu::gate): the live slots, then
// the full sizes. Bound only where this entry shuts or opens it (reduce_init, reduce_rz,
// reduce_rr); the other entries, dispatched from it, see a stand-in.
@group(0) @binding(10) var<storage, read_write> gate: array<vec4<u32>>;
// The reduced Laplacian as spmv.wgsl reads it (gather-CSR, the diagonal apart), for the
// fused spmv_dot_pap; stand-ins where its entries are split over several bindings.
@group(0) @binding(11) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(12) var<storage, read> col: array<u32>;
@group(0) @binding(13) var<storage, read> val: array<f32>;
@group(0) @binding(14) var<storage, read> diag: array<f32>;

const WG: u32 = 256u;
var<workgroup> sh: array<vec4<f32>, 256>;

// Tree sum of `v` over the workgroup into sh[0] (fixed order: deterministic).
fn workgroup_sum(lid: u32, v: vec4<f32>) -> vec4<f32> {
    sh[lid] = v;
    workgroupBarrier();
    for (var s = WG / 2u; s > 0u; s = s / 2u) {
        if (lid < s) {
            sh[lid] = sh[lid] + sh[lid + s];
        }
        workgroupBarrier();
    }
    return sh[0];
}

fn converged(rr: vec2<f32>) -> bool {
    return all((rr <= mail.tol2 * mail.bb) | (rr <= mail.eta2 * mail.ss));
}

fn row(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * params.row_stride;
}

fn wg_index(wid: vec3<u32>) -> u32 {
    return wid.x + wid.y * (params.row_stride / WG);
}

// Opens every slot of the gate (its full size) or shuts it (no workgroups).
fn set_gate(open: bool) {
    let n = arrayLength(&gate) / 2u;
    for (var k = 0u; k < n; k++) {
        let full = gate[n + k];
        gate[k] = select(vec4<u32>(0u, full.y, 1u, 0u), full, open);
    }
}

// Counts an iteration that reached `r.r = rr`; done once converged or at max_iter, which
// shuts the gate on the rest of the iterations recorded.
fn end_iteration(rr: vec2<f32>) {
    mail.rr = rr;
    mail.iters = mail.iters + 1u;
    mail.done = select(0u, 1u, converged(rr) || mail.iters >= params.max_iter);
    set_gate(mail.done == 0u);
}

// This workgroup's sum of `c` into its slot of `partials`.
fn write_partial(lid: u32, wid: vec3<u32>, c: vec4<f32>) {
    let s = workgroup_sum(lid, c);
    if (lid == 0u) {
        partials[wg_index(wid)] = s;
    }
}

// d = 0, r (the true residual from residual.wgsl), z = M^-1 r, p = z; partials of (r.z, r.r).
@compute @workgroup_size(256)
fn init_residual(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
                 @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    var c = vec4<f32>(0.0);
    if (i < params.n) {
        let ri = r[i];
        let zi = inv_diag[i] * ri;
        x[i] = vec2<f32>(0.0);
        z[i] = zi;
        p[i] = zi;
        c = vec4<f32>(ri * zi, ri * ri);
    }
    write_partial(lid, wid, c);
}

// Partials of (b.b, S.S), S the rounding scale that residual.wgsl left in `ap`.
@compute @workgroup_size(256)
fn dot_bb(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
          @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    var c = vec4<f32>(0.0);
    if (i < params.n) {
        c = vec4<f32>(b[i] * b[i], ap[i] * ap[i]);
    }
    write_partial(lid, wid, c);
}

// Partials of (p.Ap, 0, 0).
@compute @workgroup_size(256)
fn dot_pap(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
           @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    var c = vec4<f32>(0.0);
    if (i < params.n) {
        c = vec4<f32>(p[i] * ap[i], 0.0, 0.0);
    }
    write_partial(lid, wid, c);
}

// ap = A p, each row summed as spmv.wgsl sums it (the diagonal term, then the stored entries
// in order), and the partials of (p.Ap, 0, 0): the SpMV and dot_pap in one pass.
@compute @workgroup_size(256)
fn spmv_dot_pap(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
                @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    var c = vec4<f32>(0.0);
    if (i < params.n) {
        let pi = p[i];
        var acc = diag[i] * pi;
        for (var e = row_ptr[i]; e < row_ptr[i + 1u]; e++) {
            acc += val[e] * p[col[e]];
        }
        ap[i] = acc;
        c = vec4<f32>(pi * acc, 0.0, 0.0);
    }
    write_partial(lid, wid, c);
}

// One workgroup: sum of all partials, each thread a strided run in fixed order, then the tree.
fn sum_partials(lid: u32) -> vec4<f32> {
    var acc = vec4<f32>(0.0);
    for (var k = lid; k < params.n_partials; k += WG) {
        acc += partials[k];
    }
    return workgroup_sum(lid, acc);
}

@compute @workgroup_size(256)
fn reduce_init(@builtin(local_invocation_index) lid: u32) {
    let s = sum_partials(lid);
    if (lid == 0u) {
        mail.rz = s.xy;
        mail.rz_new = s.xy;
        mail.rr = s.zw;
        mail.iters = 0u;
        mail.done = select(0u, 1u, converged(s.zw) || params.max_iter == 0u);
        set_gate(mail.done == 0u);
    }
}

@compute @workgroup_size(256)
fn reduce_bb(@builtin(local_invocation_index) lid: u32) {
    let s = sum_partials(lid);
    if (lid == 0u) {
        mail.bb = s.xy;
        mail.ss = s.zw;
    }
}

@compute @workgroup_size(256)
fn reduce_pap(@builtin(local_invocation_index) lid: u32) {
    let s = sum_partials(lid);
    if (lid == 0u && mail.done == 0u) {
        mail.pap = s.xy;
        mail.rz = mail.rz_new;
    }
}

fn safe_div(a: vec2<f32>, d: vec2<f32>) -> vec2<f32> {
    return select(vec2<f32>(0.0), a / d, d != vec2<f32>(0.0));
}

// x += alpha p, r -= alpha Ap, z = M^-1 r; partials of (r.z, r.r).
@compute @workgroup_size(256)
fn update_xr(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
             @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    let running = mail.done == 0u;
    let alpha = safe_div(mail.rz, mail.pap);
    var c = vec4<f32>(0.0);
    if (i < params.n && running) {
        x[i] = x[i] + alpha * p[i];
        let ri = r[i] - alpha * ap[i];
        let zi = inv_diag[i] * ri;
        r[i] = ri;
        z[i] = zi;
        c = vec4<f32>(ri * zi, ri * ri);
    }
    write_partial(lid, wid, c);
}

@compute @workgroup_size(256)
fn reduce_rz(@builtin(local_invocation_index) lid: u32) {
    let s = sum_partials(lid);
    if (lid == 0u && mail.done == 0u) {
        mail.rz_new = s.xy;
        end_iteration(s.zw);
    }
}

// p = z + beta p.
@compute @workgroup_size(256)
fn update_p(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row(gid);
    if (i >= params.n || mail.done != 0u) {
        return;
    }
    let beta = safe_div(mail.rz_new, mail.rz);
    p[i] = z[i] + beta * p[i];
}

// d = 0, p = z (the V-cycle's z of the true residual); partials of (r.z, r.r).
@compute @workgroup_size(256)
fn init_flexible(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
                 @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    var c = vec4<f32>(0.0);
    if (i < params.n) {
        let ri = r[i];
        let zi = z[i];
        x[i] = vec2<f32>(0.0);
        p[i] = zi;
        c = vec4<f32>(ri * zi, ri * ri);
    }
    write_partial(lid, wid, c);
}

// x += alpha p, r -= alpha Ap; partials of (r.z_old, r.r), z still the previous iteration's.
@compute @workgroup_size(256)
fn update_xr_flexible(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
                      @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    let running = mail.done == 0u;
    let alpha = safe_div(mail.rz, mail.pap);
    var c = vec4<f32>(0.0);
    if (i < params.n && running) {
        x[i] = x[i] + alpha * p[i];
        let ri = r[i] - alpha * ap[i];
        r[i] = ri;
        c = vec4<f32>(ri * z[i], ri * ri);
    }
    write_partial(lid, wid, c);
}

@compute @workgroup_size(256)
fn reduce_rr(@builtin(local_invocation_index) lid: u32) {
    let s = sum_partials(lid);
    if (lid == 0u && mail.done == 0u) {
        mail.rz_mix = s.xy;
        end_iteration(s.zw);
    }
}

// Partials of (r.z, 0, 0), z the V-cycle's of the new residual.
@compute @workgroup_size(256)
fn dot_rz(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
          @builtin(workgroup_id) wid: vec3<u32>) {
    let i = row(gid);
    var c = vec4<f32>(0.0);
    if (i < params.n) {
        c = vec4<f32>(r[i] * z[i], 0.0, 0.0);
    }
    write_partial(lid, wid, c);
}

@compute @workgroup_size(256)
fn reduce_rz_flexible(@builtin(local_invocation_index) lid: u32) {
    let s = sum_partials(lid);
    if (lid == 0u && mail.done == 0u) {
        mail.rz_new = s.xy;
    }
}

// p = z + beta p, beta = (r.z_new - r.z_old) / rz_old (Polak-Ribiere).
@compute @workgroup_size(256)
fn update_p_flexible(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row(gid);
    if (i >= params.n || mail.done != 0u) {
        return;
    }
    let beta = safe_div(mail.rz_new - mail.rz_mix, mail.rz);
    p[i] = z[i] + beta * p[i];
}
