// reduce_rows: a segment's steps reduced to its cost, with a pairwise tree reduction
// in workgroup memory (WGSL has no float atomics). One workgroup per segment.
// CPU twin: src/cost/cpu/reduce_rows.rs. Structs mirror src/cost/gpu/layout.rs.

struct Params {
    segments: u32,
    steps: u32,
    points: u32,
    n_obstacles: u32,
    delta: f32,
    result_offset: u32,
    frames: u32,
    _pad1: u32,
}

struct StepCost {
    cost: f32,
    colliding: u32,
    min_clearance: f32,
    first: u32,
}

struct RowResult {
    cost: f32,
    colliding: u32,
    min_clearance: f32,
    first_step: u32,    // first step with a collision, or NONE
    first_index: u32,   // that step's first (point * n_obstacles + obstacle)
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

const WORKGROUP: u32 = 256u;
const NONE: u32 = 0xffffffffu;
const NO_DISTANCE: f32 = 3.4028235e38;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> step_costs: array<StepCost>;
@group(0) @binding(2) var<storage, read_write> results: array<RowResult>;

var<workgroup> s_cost: array<f32, WORKGROUP>;
var<workgroup> s_count: array<u32, WORKGROUP>;
var<workgroup> s_min: array<f32, WORKGROUP>;
var<workgroup> s_step: array<u32, WORKGROUP>;
var<workgroup> s_index: array<u32, WORKGROUP>;

@compute @workgroup_size(WORKGROUP)
fn main(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let seg = wid.x + wid.y * nwg.x;
    let t = lid.x;
    var c = 0.0;
    var n = 0u;
    var m = NO_DISTANCE;
    var fs = NONE;
    var fi = NONE;
    if (seg < params.segments) {
        // contiguous blocks per invocation, so the tree below sums neighbours pairwise
        let per = (params.steps + WORKGROUP - 1u) / WORKGROUP;
        let start = t * per;
        let end = min(start + per, params.steps);
        for (var k = start; k < end; k++) {
            let s = step_costs[seg * params.steps + k];
            c += s.cost;
            n += s.colliding;
            m = min(m, s.min_clearance);
            if (fs == NONE && s.first != NONE) {
                fs = k;
                fi = s.first;
            }
        }
    }
    s_cost[t] = c;
    s_count[t] = n;
    s_min[t] = m;
    s_step[t] = fs;
    s_index[t] = fi;
    workgroupBarrier();
    for (var stride = WORKGROUP / 2u; stride > 0u; stride = stride / 2u) {
        if (t < stride) {
            s_cost[t] = s_cost[t] + s_cost[t + stride];
            s_count[t] = s_count[t] + s_count[t + stride];
            s_min[t] = min(s_min[t], s_min[t + stride]);
            if (s_step[t + stride] < s_step[t]) {
                s_step[t] = s_step[t + stride];
                s_index[t] = s_index[t + stride];
            }
        }
        workgroupBarrier();
    }
    if (t == 0u && seg < params.segments) {
        results[params.result_offset + seg] =
            RowResult(s_cost[0], s_count[0], s_min[0], s_step[0], s_index[0], 0u, 0u, 0u);
    }
}
