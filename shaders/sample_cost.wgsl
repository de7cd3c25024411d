// sample_cost: the cost of one step of one row (segment), over all body points and
// obstacles (paper eq. 11-13). One invocation per (segment, step).
// CPU twin: src/cost/cpu/sample_cost.rs. Structs mirror src/cost/gpu/layout.rs.

struct Params {
    segments: u32,      // segments (GPU rows) in this chunk
    steps: u32,         // steps per segment
    points: u32,        // body points per step
    n_obstacles: u32,
    delta: f32,         // 1/delta is the largest cost one sample adds (m)
    result_offset: u32, // where this chunk's segments start in the results buffer
    _pad0: u32,
    _pad1: u32,
}

struct StepCost {
    cost: f32,          // sum_j sum_i 1 / (d_i + delta), Kahan-compensated
    colliding: u32,     // samples with d = 0
    min_clearance: f32, // smallest max(0, max_h dhat_h); NO_DISTANCE with no obstacles
    first: u32,         // first colliding point * n_obstacles + obstacle, or NONE
}

const WORKGROUP: u32 = 64u;
const NONE: u32 = 0xffffffffu;
const NO_DISTANCE: f32 = 3.4028235e38;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> points: array<vec4<f32>>;   // [x, y, z, r]
@group(0) @binding(2) var<storage, read> planes: array<vec4<f32>>;   // [nx, ny, nz, o]
@group(0) @binding(3) var<storage, read> ranges: array<vec4<u32>>;   // [first, count, mask, 0]
@group(0) @binding(4) var<storage, read_write> step_costs: array<StepCost>;
@group(0) @binding(5) var<storage, read> masks: array<u32>;          // allowed-contact skip bits

@compute @workgroup_size(WORKGROUP)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let idx = gid.x + gid.y * nwg.x * WORKGROUP;
    if (idx >= params.segments * params.steps) {
        return;
    }
    let base = idx * params.points;
    var sum = 0.0;
    var comp = 0.0;
    var colliding = 0u;
    var min_h = NO_DISTANCE;
    var first = NONE;
    for (var j = 0u; j < params.points; j++) {
        let b = points[base + j];
        for (var i = 0u; i < params.n_obstacles; i++) {
            let rg = ranges[i];
            if (rg.z != NONE && ((masks[rg.z + j / 32u] >> (j % 32u)) & 1u) == 1u) {
                continue; // an allowed contact: no cost, no collision
            }
            var h = 0.0;
            var top = -NO_DISTANCE;
            for (var k = 0u; k < rg.y; k++) {
                let p = planes[rg.x + k];
                let dh = p.x * b.x + p.y * b.y + p.z * b.z - p.w - b.w;
                h += max(dh, 0.0);
                top = max(top, dh);
            }
            let term = 1.0 / (2.0 * h + params.delta);
            let y = term - comp;
            let t = sum + y;
            comp = (t - sum) - y;
            sum = t;
            if (h <= 0.0) {
                colliding += 1u;
                if (first == NONE) {
                    first = j * params.n_obstacles + i;
                }
            }
            min_h = min(min_h, max(top, 0.0));
        }
    }
    step_costs[idx] = StepCost(sum, colliding, min_h, first);
}
