// sample_cost: the cost of every step of one row (segment), over all body spheres and
// obstacles (paper eq. 11-13), and the row's totals. One workgroup per segment: its
// invocations take steps lid, lid + WORKGROUP, ... (consecutive invocations, consecutive
// steps: coalesced pose reads), then a fixed-order pairwise tree in workgroup memory
// reduces them to one RowResult (WGSL has no float atomics). Per-step costs are written
// only when the profile is asked for.
// Per (frame, obstacle) the frame's bounding sphere decides each plane first: wholly
// outside it (by more than MARGIN), every sphere's excess over it is positive and the
// plane adds to one linear function of the sphere's centre and radius (moved into the
// frame once); wholly inside, it adds nothing; the planes it straddles are evaluated per
// sphere, posed in the world. A box's opposite faces come as one slab (`|n . x - m| <=
// w`): one dot product decides or evaluates both planes, exactly (at most one of the
// two excesses is positive, as w >= 0), as in the CPU's f32 kernel; the f64 twin takes
// the two planes one by one.
// A dispatch evaluates the frames and obstacles of its pass (Params): all of them, but on
// llvmpipe, whose loop limit a long score would pass; there the host splits the score
// (src/cost/gpu/layout.rs score_passes) and combines the passes' row results.
// CPU twins: src/cost/reference/sample_cost.rs (a step) and src/cost/reference/reduce_rows.rs (the
// row). Structs mirror src/cost/gpu/layout.rs and src/batch.rs.

struct Params {
    segments: u32,      // segments (GPU rows) in this chunk
    steps: u32,         // steps per segment
    points: u32,        // body spheres per step
    n_obstacles: u32,
    delta: f32,         // 1/delta is the largest cost one sample adds (m)
    result_offset: u32, // where this chunk's segments start in the results buffer
    frames: u32,        // frames per step (poses per step)
    profile: u32,       // 1: write every step's cost to step_costs
    obstacles_from: u32, // this pass evaluates obstacles obstacles_from .. obstacles_to
    obstacles_to: u32,  // of n_obstacles and frames frames_from .. frames_to of frames
    frames_from: u32,   // (a split keeps llvmpipe within its loop limit; indices of
    frames_to: u32,     // spheres and obstacles stay global)
}

struct StepCost {
    cost: f32,          // sum_j sum_i 1 / (d_i + delta), summed pairwise (see Cascade)
    colliding: u32,     // samples with d = 0
    min_clearance: f32, // smallest clearance bound max(0, max_h dhat_h) or less; NO_DISTANCE with no obstacles
    first: u32,         // first colliding point * n_obstacles + obstacle, or NONE
}

struct FrameSpheres {
    first: u32,         // spheres[first .. first + count] ride on this frame
    count: u32,
    _pad0: u32,
    _pad1: u32,
    bound: vec4<f32>,   // a sphere (centre in the frame, radius) holding all of them
}

// Level k holds the sum of 2^k blocks while bit k of the block count is set; the sums
// carried out of the top level add up in `beyond`.
struct Cascade {
    l0: f32,
    l1: f32,
    l2: f32,
    l3: f32,
    l4: f32,
    l5: f32,
    l6: f32,
    l7: f32,
    l8: f32,
    l9: f32,
    l10: f32,
    l11: f32,
    beyond: f32,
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

const WORKGROUP: u32 = 64u;
const NONE: u32 = 0xffffffffu;
const NO_DISTANCE: f32 = 3.4028235e38;
const MARGIN: f32 = 1e-6;
// frames with at most this many spheres test each sphere against every plane (no
// bound decisions); src/batch.rs DIRECT_SPHERES
const DIRECT_SPHERES: u32 = 12u;
// The pairwise cascade that sums a step's (frame, obstacle) blocks: Cascade's levels
// l0 .. l11, named registers (a dynamically indexed array would live in a GPU's local
// memory, a load and a store per block); 2^12 blocks before the top level's sums run
// on in `beyond`. Pairwise sums keep their accuracy under fast math (Metal's, say),
// which may legally drop a Kahan compensation: their bound, (block length + log2
// blocks) ulp up to 2^12 blocks, needs no rounding quirk to survive reassociation.

@group(0) @binding(0) var<uniform> params: Params;
// rows of [R | t] as [frame][row][invocation]: consecutive invocations read consecutive
// vec4s (coalesced); the host transposes the batch's [invocation][frame] once at load
@group(0) @binding(1) var<storage, read> poses: array<vec4<f32>>;
// per obstacle: its slabs, two vec4 each ([nx, ny, nz, m], [w, o1, o2, 0]: the planes
// n . x <= o1 = m + w and -n . x <= o2 = w - m), then its single planes [nx, ny, nz, o];
// src/cost/gpu/layout.rs GpuObstacles
@group(0) @binding(2) var<storage, read> planes: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> ranges: array<vec4<u32>>;   // [first, slabs, singles, mask]
@group(0) @binding(4) var<storage, read_write> step_costs: array<StepCost>;
@group(0) @binding(5) var<storage, read> masks: array<u32>;          // allowed-contact skip bits
@group(0) @binding(6) var<storage, read> spheres: array<vec4<f32>>;  // [x, y, z, r] in the frame
@group(0) @binding(7) var<storage, read> frame_spheres: array<FrameSpheres>;
@group(0) @binding(8) var<storage, read_write> results: array<RowResult>;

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
    if (seg >= params.segments) {
        return; // the whole workgroup: the barriers below stay uniform
    }
    let t = lid.x;
    var c = 0.0;
    var n = 0u;
    var m = NO_DISTANCE;
    var fs = NONE;
    var fi = NONE;
    for (var k = t; k < params.steps; k += WORKGROUP) {
        let idx = seg * params.steps + k;
        let s = step_cost(idx);
        if (params.profile != 0u) {
            step_costs[idx] = s;
        }
        c += s.cost;
        n += s.colliding;
        m = min(m, s.min_clearance);
        if (fs == NONE && s.first != NONE) {
            fs = k; // this invocation's steps rise: its first is its earliest
            fi = s.first;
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
    if (t == 0u) {
        results[params.result_offset + seg] =
            RowResult(s_cost[0], s_count[0], s_min[0], s_step[0], s_index[0], 0u, 0u, 0u);
    }
}

// The cost of invocation `idx` (segment * steps + step) of this chunk.
fn step_cost(idx: u32) -> StepCost {
    let n_inv = params.segments * params.steps;
    // a block's terms are summed in order (a few dozen), the blocks pairwise
    var cascade: Cascade;
    var blocks = 0u;
    var colliding = 0u;
    var min_h = NO_DISTANCE;
    var first = NONE;
    // the loops count from 0 and offset (llvmpipe runs loops that start at a uniform
    // about 10 % slower)
    let pass_frames = params.frames_to - params.frames_from;
    let pass_obstacles = params.obstacles_to - params.obstacles_from;
    for (var fk = 0u; fk < pass_frames; fk++) {
        let f = params.frames_from + fk;
        let fs = frame_spheres[f];
        if (fs.count == 0u) {
            continue;
        }
        let r0 = poses[(3u * f) * n_inv + idx];
        let r1 = poses[(3u * f + 1u) * n_inv + idx];
        let r2 = poses[(3u * f + 2u) * n_inv + idx];
        let c = fs.bound.xyz;
        let cw = vec3<f32>(
            r0.x * c.x + r0.y * c.y + r0.z * c.z + r0.w,
            r1.x * c.x + r1.y * c.y + r1.z * c.z + r1.w,
            r2.x * c.x + r2.y * c.y + r2.z * c.z + r2.w,
        );
        // a frame of few spheres: every sphere against every plane, nothing decided
        let direct = fs.count <= DIRECT_SPHERES;
        let reach = fs.bound.w + MARGIN;
        for (var ik = 0u; ik < pass_obstacles; ik++) {
            let i = params.obstacles_from + ik;
            let rg = ranges[i];
            var a = vec3<f32>(0.0, 0.0, 0.0);
            var b = 0.0;
            var n_active = 0u;
            var decided = true;
            var top0 = -NO_DISTANCE;
            let singles = rg.x + 2u * rg.y;
            for (var k = 0u; k < select(rg.y, 0u, direct); k++) {
                let p = planes[rg.x + 2u * k];
                let q = planes[rg.x + 2u * k + 1u];
                let u = p.x * cw.x + p.y * cw.y + p.z * cw.z - p.w;
                let sh = abs(u) - q.x;
                if (sh >= reach) {
                    // outside the face on u's side (the other is then decided inside)
                    if (u > 0.0) {
                        a += p.xyz;
                        b += q.y;
                    } else {
                        a -= p.xyz;
                        b += q.z;
                    }
                    n_active += 1u;
                    top0 = max(top0, sh - reach);
                } else if (sh > -reach) {
                    decided = false;
                }
            }
            for (var k = 0u; k < select(rg.z, 0u, direct); k++) {
                let p = planes[singles + k];
                let sh = p.x * cw.x + p.y * cw.y + p.z * cw.z - p.w;
                if (sh >= reach) {
                    a += p.xyz;
                    b += p.w;
                    n_active += 1u;
                    top0 = max(top0, sh - reach);
                } else if (sh > -reach) {
                    decided = false;
                }
            }
            // A . (R c + t) - B = (R^T A) . c - (B - A . t)
            let al = vec3<f32>(
                r0.x * a.x + r1.x * a.y + r2.x * a.z,
                r0.y * a.x + r1.y * a.y + r2.y * a.z,
                r0.z * a.x + r1.z * a.y + r2.z * a.z,
            );
            let bl = b - (a.x * r0.w + a.y * r1.w + a.z * r2.w);
            let kf = f32(n_active);
            var block = 0.0;
            for (var j = fs.first; j < fs.first + fs.count; j++) {
                if (rg.w != NONE && ((masks[rg.w + j / 32u] >> (j % 32u)) & 1u) == 1u) {
                    continue; // an allowed contact: no cost, no collision
                }
                let s = spheres[j];
                var h = 0.0;
                var top = top0;
                if (n_active > 0u) {
                    h = al.x * s.x + al.y * s.y + al.z * s.z - bl - kf * s.w;
                }
                if (direct || !decided) {
                    // the planes the bound straddles (all of a direct frame's), per
                    // sphere (decided ones as above)
                    let w = vec3<f32>(
                        r0.x * s.x + r0.y * s.y + r0.z * s.z + r0.w,
                        r1.x * s.x + r1.y * s.y + r1.z * s.z + r1.w,
                        r2.x * s.x + r2.y * s.y + r2.z * s.z + r2.w,
                    );
                    for (var k = 0u; k < rg.y; k++) {
                        let p = planes[rg.x + 2u * k];
                        let q = planes[rg.x + 2u * k + 1u];
                        if (!direct) {
                            let sh = abs(p.x * cw.x + p.y * cw.y + p.z * cw.z - p.w) - q.x;
                            if (sh >= reach || sh <= -reach) {
                                continue;
                            }
                        }
                        let dh = abs(p.x * w.x + p.y * w.y + p.z * w.z - p.w) - q.x - s.w;
                        h += max(dh, 0.0);
                        top = max(top, dh);
                    }
                    for (var k = 0u; k < rg.z; k++) {
                        let p = planes[singles + k];
                        if (!direct) {
                            let sh = p.x * cw.x + p.y * cw.y + p.z * cw.z - p.w;
                            if (sh >= reach || sh <= -reach) {
                                continue;
                            }
                        }
                        let dh = p.x * w.x + p.y * w.y + p.z * w.z - p.w - s.w;
                        h += max(dh, 0.0);
                        top = max(top, dh);
                    }
                }
                block += 1.0 / (2.0 * h + params.delta);
                if (h <= 0.0) {
                    colliding += 1u;
                    first = min(first, j * params.n_obstacles + i);
                }
                min_h = min(min_h, max(top, 0.0));
            }
            push_block(&cascade, block, blocks);
            blocks += 1u;
        }
    }
    return StepCost(cascade_sum(&cascade, blocks), colliding, min_h, first);
}

// Push block number `n` (0, 1, ...): each pair of equal levels merges, the older sum
// on the left (a binary counter); the count is uniform, so every branch is too.
fn push_block(c: ptr<function, Cascade>, block: f32, n: u32) {
    var x = block;
    var carry = true;
    if (carry) {
        carry = (n & 1u) != 0u;
        if (carry) {
            x = (*c).l0 + x;
        } else {
            (*c).l0 = x;
        }
    }
    if (carry) {
        carry = (n & 2u) != 0u;
        if (carry) {
            x = (*c).l1 + x;
        } else {
            (*c).l1 = x;
        }
    }
    if (carry) {
        carry = (n & 4u) != 0u;
        if (carry) {
            x = (*c).l2 + x;
        } else {
            (*c).l2 = x;
        }
    }
    if (carry) {
        carry = (n & 8u) != 0u;
        if (carry) {
            x = (*c).l3 + x;
        } else {
            (*c).l3 = x;
        }
    }
    if (carry) {
        carry = (n & 16u) != 0u;
        if (carry) {
            x = (*c).l4 + x;
        } else {
            (*c).l4 = x;
        }
    }
    if (carry) {
        carry = (n & 32u) != 0u;
        if (carry) {
            x = (*c).l5 + x;
        } else {
            (*c).l5 = x;
        }
    }
    if (carry) {
        carry = (n & 64u) != 0u;
        if (carry) {
            x = (*c).l6 + x;
        } else {
            (*c).l6 = x;
        }
    }
    if (carry) {
        carry = (n & 128u) != 0u;
        if (carry) {
            x = (*c).l7 + x;
        } else {
            (*c).l7 = x;
        }
    }
    if (carry) {
        carry = (n & 256u) != 0u;
        if (carry) {
            x = (*c).l8 + x;
        } else {
            (*c).l8 = x;
        }
    }
    if (carry) {
        carry = (n & 512u) != 0u;
        if (carry) {
            x = (*c).l9 + x;
        } else {
            (*c).l9 = x;
        }
    }
    if (carry) {
        carry = (n & 1024u) != 0u;
        if (carry) {
            x = (*c).l10 + x;
        } else {
            (*c).l10 = x;
        }
    }
    if (carry) {
        carry = (n & 2048u) != 0u;
        if (carry) {
            x = (*c).l11 + x;
        } else {
            (*c).l11 = x;
        }
    }
    if (carry) {
        (*c).beyond += x;
    }
}

// The sum of the `n` blocks pushed: the levels from the lowest, each on the left.
fn cascade_sum(c: ptr<function, Cascade>, n: u32) -> f32 {
    var sum = 0.0;
    if ((n & 1u) != 0u) {
        sum = (*c).l0 + sum;
    }
    if ((n & 2u) != 0u) {
        sum = (*c).l1 + sum;
    }
    if ((n & 4u) != 0u) {
        sum = (*c).l2 + sum;
    }
    if ((n & 8u) != 0u) {
        sum = (*c).l3 + sum;
    }
    if ((n & 16u) != 0u) {
        sum = (*c).l4 + sum;
    }
    if ((n & 32u) != 0u) {
        sum = (*c).l5 + sum;
    }
    if ((n & 64u) != 0u) {
        sum = (*c).l6 + sum;
    }
    if ((n & 128u) != 0u) {
        sum = (*c).l7 + sum;
    }
    if ((n & 256u) != 0u) {
        sum = (*c).l8 + sum;
    }
    if ((n & 512u) != 0u) {
        sum = (*c).l9 + sum;
    }
    if ((n & 1024u) != 0u) {
        sum = (*c).l10 + sum;
    }
    if ((n & 2048u) != 0u) {
        sum = (*c).l11 + sum;
    }
    if (n >= 4096u) {
        sum = (*c).beyond + sum;
    }
    return sum;
}
