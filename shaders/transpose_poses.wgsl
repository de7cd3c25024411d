// transpose_poses: a chunk's frame poses from the batch's order, [invocation][frame][row
// of R | t], to the order sample_cost reads, [frame][row][invocation], so that
// consecutive sample_cost invocations read consecutive vec4s (coalesced). Run once per
// chunk at load: reads are coalesced here, the writes scatter once. One invocation per
// vec4; the values are moved, nothing is computed.
// CPU twin: src/cost/reference/transpose_poses.rs. Params mirrors src/cost/gpu/layout.rs.

struct Params {
    segments: u32,
    steps: u32,
    points: u32,
    n_obstacles: u32,
    delta: f32,
    result_offset: u32,
    frames: u32,
    profile: u32,
    obstacles_from: u32,
    obstacles_to: u32,
    frames_from: u32,
    frames_to: u32,
}

const WORKGROUP: u32 = 256u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> batch_order: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> kernel_order: array<vec4<f32>>;

@compute @workgroup_size(WORKGROUP)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * WORKGROUP;
    let n_inv = params.segments * params.steps;
    let per = params.frames * 3u;
    if (i >= n_inv * per) {
        return;
    }
    kernel_order[(i % per) * n_inv + i / per] = batch_order[i];
}
