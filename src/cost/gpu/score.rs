//! Scoring the resident batch: encode and submit a score's passes, then read its
//! segments back into rows.

use std::time::Instant;

use super::buffers::{BindCache, Resident, Stamps, bind_group, exact, map_for_read, mapped};
use super::layout::{GpuObstacles, NO_DISTANCE, NONE, Params, Pass, RowResult, StepCost};
use super::{CollisionIndex, CostParams, GpuBackend, InFlight, MAX_IN_FLIGHT, Pending, RowCost};
use crate::batch::PackedObstacles;
use crate::error::{Error, Result};

/// The buffers one score binds, and the bytes bound of each (planes, ranges, masks,
/// row results).
struct Tables {
    planes: wgpu::Buffer,
    ranges: wgpu::Buffer,
    masks: wgpu::Buffer,
    results: wgpu::Buffer,
    staging: wgpu::Buffer,
    /// The scene tables are in uniform buffers.
    uniform: bool,
    bytes: [u64; 4],
}

impl GpuBackend {
    /// Encode and submit one score (its readback mapped, not waited for) and queue it
    /// in flight; `Some` instead, with the results at once, when the batch has no
    /// chunks (nothing for the device to do).
    pub(super) fn submit_or_empty(
        &mut self,
        obstacles: &PackedObstacles,
        params: &CostParams,
    ) -> Result<Option<Vec<RowCost>>> {
        self.check_can_submit(params.profile)?;
        let res = self
            .resident
            .as_ref()
            .ok_or_else(|| Error::Backend("score called before load".into()))?;
        self.check_lost()?;
        crate::cost::reference::check_obstacles(obstacles, res.points)?;
        if obstacles.has_pieces() {
            // an object of several pieces: its nearest piece, on the CPU kernel
            return self.score_pieces(obstacles, params).map(Some);
        }
        let n_obs = obstacles.len() as u32;
        if res.chunks.is_empty() {
            let empty = RowCost {
                cost: 0.0,
                colliding_samples: 0,
                min_clearance: f64::INFINITY,
                first_collision: None,
                profile: params.profile.then(|| vec![0.0; res.steps]),
                self_contact: None,
                object_contact: None,
            };
            return Ok(Some(vec![empty; res.rows]));
        }
        let t = Instant::now();
        let slot = self.next_slot;
        let max = self.max_buffer;
        let n_seg = res.segments.len() as u64;
        let gpu_obstacles = GpuObstacles::new(obstacles);
        // on llvmpipe, passes over the frames and obstacles that each stay within its
        // loop limit
        let passes = self.plan_passes(res, &gpu_obstacles)?;
        // each pass writes its own block of row results
        let seg_bytes = n_seg * std::mem::size_of::<RowResult>() as u64;
        let res_bytes = seg_bytes * passes.len() as u64;
        let most = self.summary.max_storage_buffer_binding_size;
        if res_bytes > most {
            return Err(Error::Backend(format!(
                "{}: the row results of {} segments in {} passes (the adapter's loop limit) \
                 need {res_bytes} B, more than its largest storage binding ({most} B): score \
                 fewer grasps at once, or with the CPU backend (`--backend cpu`)",
                self.summary.name,
                n_seg,
                passes.len(),
            )));
        }
        let uniform = res.uniform;
        let tables =
            self.write_tables(uniform, &gpu_obstacles, &obstacles.masks, res_bytes, slot)?;
        let Tables {
            planes,
            ranges,
            masks,
            results,
            staging,
            uniform,
            bytes: [plane_bytes, range_bytes, mask_bytes, res_bytes],
        } = tables;
        let res = self.resident.as_ref().expect("checked above");
        let total_steps: u64 = res
            .chunks
            .iter()
            .map(|c| c.segments as u64 * c.steps as u64)
            .sum();
        // each pass's step costs after the one before
        let pass_profile_bytes = total_steps * std::mem::size_of::<StepCost>() as u64;
        let profile_bytes = pass_profile_bytes * passes.len() as u64;
        let profile_staging = match params.profile {
            true => Some(
                self.profile_staging
                    .get(&self.device, profile_bytes, max)?
                    .0,
            ),
            false => None,
        };
        let key = (
            self.generation,
            [plane_bytes, range_bytes, mask_bytes, res_bytes],
            uniform,
        );
        let pipeline = match (uniform, &self.sample_uniform) {
            (true, Some(p)) => p,
            _ => &self.sample,
        };
        self.binds.resize_with(res.chunks.len(), || None);
        let n_chunks = res.chunks.len();
        let n_passes = passes.len();
        let mut enc: Option<wgpu::CommandEncoder> = None;
        for (pi, pass) in passes.iter().enumerate() {
            // a pass's params are written before its own submission (a queue write
            // lands at the start of the next submit), so each pass is submitted alone
            if let Some(e) = enc.take() {
                self.queue.submit([e.finish()]);
            }
            let e = enc.insert(self.device.create_command_encoder(
                &wgpu::CommandEncoderDescriptor {
                    label: Some("score"),
                },
            ));
            let mut profile_offset = pi as u64 * pass_profile_bytes;
            for (ci, c) in res.chunks.iter().enumerate() {
                let p = Params {
                    segments: c.segments,
                    steps: c.steps,
                    points: res.points as u32,
                    n_obstacles: n_obs,
                    delta: params.delta as f32,
                    result_offset: pi as u32 * n_seg as u32 + c.result_offset,
                    frames: res.frames as u32,
                    profile: params.profile as u32,
                    obstacles_from: pass.obstacles.start,
                    obstacles_to: pass.obstacles.end,
                    frames_from: pass.frames.start,
                    frames_to: pass.frames.end,
                };
                self.queue
                    .write_buffer(&c.params, 0, bytemuck::bytes_of(&p));
                // bind groups are made once per chunk and kept while the buffers and the
                // bytes bound stay the same (a live loop's every frame)
                if self.binds[ci].as_ref().is_none_or(|b| b.key != key) {
                    let sample = bind_group(
                        &self.device,
                        "sample_cost",
                        pipeline,
                        [
                            c.params.as_entire_binding(),
                            c.points.as_entire_binding(),
                            exact(&planes, plane_bytes),
                            exact(&ranges, range_bytes),
                            c.step_costs.as_entire_binding(),
                            exact(&masks, mask_bytes),
                            res.spheres.as_entire_binding(),
                            res.frame_spheres.as_entire_binding(),
                            exact(&results, res_bytes),
                        ],
                    );
                    self.binds[ci] = Some(BindCache { key, sample });
                }
                let bind = self.binds[ci].as_ref().expect("just made");
                let invocations = c.segments as u64 * c.steps as u64;
                // one workgroup per segment
                let (sx, sy) = self.dispatch_dims(c.segments);
                {
                    let (first, last) =
                        (pi == 0 && ci == 0, pi + 1 == n_passes && ci + 1 == n_chunks);
                    let mut cpass = e.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("sample_cost"),
                        timestamp_writes: self.stamps.as_ref().and_then(|s| s.writes(first, last)),
                    });
                    cpass.set_pipeline(pipeline);
                    cpass.set_bind_group(0, &bind.sample, &[]);
                    cpass.dispatch_workgroups(sx, sy, 1);
                }
                if let Some(ps) = &profile_staging {
                    let size = invocations * std::mem::size_of::<StepCost>() as u64;
                    e.copy_buffer_to_buffer(&c.step_costs, 0, ps, profile_offset, size);
                    profile_offset += size;
                }
            }
        }
        let mut enc = enc.expect("at least one pass");
        enc.copy_buffer_to_buffer(&results, 0, &staging, 0, res_bytes);
        if let Some(s) = &self.stamps {
            enc.resolve_query_set(&s.set, 0..2, &s.resolve, 0);
            enc.copy_buffer_to_buffer(&s.resolve, 0, &s.read[slot], 0, Stamps::BYTES);
        }
        let submission = self.queue.submit([enc.finish()]);
        // every readback is mapped before the one wait
        let stamp_map = self
            .stamps
            .as_ref()
            .map(|s| map_for_read(&s.read[slot], Stamps::BYTES));
        let seg_map = map_for_read(&staging, res_bytes);
        let step_map = profile_staging
            .as_ref()
            .map(|ps| map_for_read(ps, profile_bytes));
        self.next_slot = (slot + 1) % MAX_IN_FLIGHT;
        self.in_flight.push_back(Pending::Device(InFlight {
            submission,
            slot,
            staging,
            res_bytes,
            passes: n_passes,
            n_obs,
            profile: profile_staging.map(|ps| (ps, profile_bytes)),
            seg_map,
            step_map,
            stamp_map,
            started: t,
        }));
        Ok(None)
    }

    /// Write a score's scene tables (planes, obstacle ranges, allowed-contact masks) into
    /// the grown buffers, in uniform tables when the resident spheres are
    /// (`res_uniform`) and the planes and ranges fit too; with the buffers for its
    /// `res_bytes` of row results and the staging buffer of `slot`.
    fn write_tables(
        &mut self,
        res_uniform: bool,
        gpu_obstacles: &GpuObstacles,
        masks: &[u32],
        res_bytes: u64,
        slot: usize,
    ) -> Result<Tables> {
        let max = self.max_buffer;
        let plane_bytes = (gpu_obstacles.planes.len() * 16) as u64;
        let range_bytes = (gpu_obstacles.ranges.len() * 16) as u64;
        // the scene tables in uniform buffers when all of them fit: a uniform binding is
        // the whole table
        let table = self.uniform_vec4s as u64 * 16;
        let uniform = res_uniform && plane_bytes <= table && range_bytes <= table;
        self.last_uniform = uniform;
        let (plane_bytes, range_bytes) = match uniform {
            true => (table, table),
            false => (plane_bytes, range_bytes),
        };
        // at least one word: a binding is never empty
        let mask_words: &[u32] = if masks.is_empty() { &[0] } else { masks };
        let mask_bytes = (mask_words.len() * 4) as u64;
        let (planes, new_planes) = self.planes.get(&self.device, plane_bytes, max)?;
        let (ranges, new_ranges) = self.ranges.get(&self.device, range_bytes, max)?;
        let (mask_buf, new_masks) = self.masks.get(&self.device, mask_bytes, max)?;
        let (results, new_results) = self.results.get(&self.device, res_bytes, max)?;
        let (staging, _) = self.staging[slot].get(&self.device, res_bytes, max)?;
        if new_planes || new_ranges || new_masks || new_results {
            self.generation += 1;
        }
        self.queue
            .write_buffer(&mask_buf, 0, bytemuck::cast_slice(mask_words));
        if !gpu_obstacles.planes.is_empty() {
            self.queue
                .write_buffer(&planes, 0, bytemuck::cast_slice(&gpu_obstacles.planes));
        }
        if !gpu_obstacles.ranges.is_empty() {
            self.queue
                .write_buffer(&ranges, 0, bytemuck::cast_slice(&gpu_obstacles.ranges));
        }
        Ok(Tables {
            planes,
            ranges,
            masks: mask_buf,
            results,
            staging,
            uniform,
            bytes: [plane_bytes, range_bytes, mask_bytes, res_bytes],
        })
    }

    /// Whether another score may be submitted now (one with a profile only alone).
    fn check_can_submit(&self, profile: bool) -> Result<()> {
        if self.in_flight.len() >= MAX_IN_FLIGHT {
            return Err(Error::Backend(format!(
                "submit: {MAX_IN_FLIGHT} scores are already in flight; finish one first"
            )));
        }
        if profile && !self.in_flight.is_empty()
            || self
                .in_flight
                .iter()
                .any(|p| matches!(p, Pending::Device(f) if f.profile.is_some()))
        {
            return Err(Error::Backend(
                "submit: a score with a profile is scored alone (finish the others first)".into(),
            ));
        }
        Ok(())
    }

    /// The passes a score takes over the frames and obstacles: one, but on an adapter
    /// with a loop limit (llvmpipe), where each pass stays within it.
    fn plan_passes(&self, res: &Resident, gpu_obstacles: &GpuObstacles) -> Result<Vec<Pass>> {
        let steps = res.chunks.iter().map(|c| c.steps).max().unwrap_or(0);
        let steps = steps.div_ceil(self.sample_wg.max(1)) as u64;
        super::layout::score_passes(
            steps,
            &res.frame_counts,
            &gpu_obstacles.ranges,
            self.loop_limit,
        )
        .map_err(|u| {
            let r = gpu_obstacles
                .ranges
                .get(u.obstacle)
                .copied()
                .unwrap_or_default();
            Error::Backend(format!(
                "{}: this adapter ends a shader invocation's loops after {} iterations in \
                 all, and frame {}'s {} body spheres against obstacle {} ({} planes) alone \
                 could need {} ({} steps per invocation): its results would be cut short. \
                 Score it with the CPU backend (`--backend cpu`) or on a hardware GPU",
                self.summary.name,
                self.loop_limit.unwrap_or(0),
                u.frame,
                res.frame_counts.get(u.frame).copied().unwrap_or(0),
                u.obstacle,
                2 * r[1] + r[2],
                u.bound,
                steps,
            ))
        })
    }

    /// Wait for the score `f` and read its results back (its staging buffers are
    /// unmapped on every path, errors included, so they can be mapped again).
    pub(super) fn read_back(&mut self, f: InFlight) -> Result<Vec<RowCost>> {
        let res = self
            .resident
            .as_ref()
            .ok_or_else(|| Error::Backend("finish: no batch is loaded".into()))?;
        let InFlight {
            submission,
            slot,
            staging,
            res_bytes,
            passes,
            n_obs,
            profile,
            seg_map,
            step_map,
            stamp_map,
            started,
        } = f;
        let (profile_staging, profile_bytes) = match profile {
            Some((b, n)) => (Some(b), n),
            None => (None, 0),
        };
        // on any error the maps are dropped too, so the next score can map again
        let waited = self.wait_for(submission);
        self.timing.kernel_s = started.elapsed().as_secs_f64();
        self.timing.device_kernel_s = None;
        self.timing.score_passes = Some(passes as u32);
        if let (Some(s), Some(m)) = (&self.stamps, stamp_map) {
            if waited.is_ok() {
                self.timing.device_kernel_s = mapped(&s.read[slot], Stamps::BYTES, m)
                    .ok()
                    .and_then(|v| s.seconds(&v));
            }
            s.read[slot].unmap();
        }
        let t = Instant::now();
        let out = waited.and_then(|()| -> Result<Vec<RowCost>> {
            let seg_view = mapped(&staging, res_bytes, seg_map)?;
            let step_view = match (&profile_staging, step_map) {
                (Some(ps), Some(m)) => Some(mapped(ps, profile_bytes, m)?),
                _ => None,
            };
            self.take_errors()?;
            let seg_results: &[RowResult] = bytemuck::cast_slice(&seg_view);
            let step_results: Option<&[StepCost]> =
                step_view.as_ref().map(|v| bytemuck::cast_slice(v));
            Ok(rows_from_segments(
                res,
                seg_results,
                step_results,
                passes,
                n_obs,
            ))
        });
        staging.unmap();
        if let Some(ps) = &profile_staging {
            ps.unmap();
        }
        let out = out?;
        self.timing.readback_s = t.elapsed().as_secs_f64();
        Ok(out)
    }
}

/// The row results of a score from its segments' (in step order, one block per pass):
/// sums, the least clearance, the earliest collision; the step costs per row where
/// `step_results` (a profile) was read back.
fn rows_from_segments(
    res: &Resident,
    seg_results: &[RowResult],
    step_results: Option<&[StepCost]>,
    passes: usize,
    n_obs: u32,
) -> Vec<RowCost> {
    // segments back into rows, in step order
    let mut out: Vec<RowCost> = (0..res.rows)
        .map(|_| RowCost {
            cost: 0.0,
            colliding_samples: 0,
            min_clearance: f64::INFINITY,
            first_collision: None,
            profile: step_results
                .is_some()
                .then(|| Vec::with_capacity(res.steps)),
            self_contact: None,
            object_contact: None,
        })
        .collect();
    let mut step_done = vec![0usize; res.rows];
    let mut cursor = 0usize;
    let n_seg = res.segments.len();
    let pass_steps = step_results.map_or(0, |s| s.len() / passes.max(1));
    for (si, seg) in res.segments.iter().enumerate() {
        let o = &mut out[seg.row];
        // the segment's results from every obstacle pass: sums, the least
        // clearance, the earliest (step, point * obstacles + obstacle)
        let mut first = (NONE, NONE);
        for r in (0..passes).map(|p| &seg_results[p * n_seg + si]) {
            o.cost += r.cost as f64;
            o.colliding_samples += r.colliding as u64;
            if r.min_clearance < NO_DISTANCE {
                o.min_clearance = o.min_clearance.min(r.min_clearance as f64);
            }
            first = first.min((r.first_step, r.first_index));
        }
        if o.first_collision.is_none() && first.0 != NONE {
            let m = n_obs.max(1);
            o.first_collision = Some(CollisionIndex {
                step: (step_done[seg.row] + first.0 as usize) as u32,
                point: first.1 / m,
                obstacle: first.1 % m,
            });
        }
        if let (Some(p), Some(steps)) = (o.profile.as_mut(), step_results) {
            p.extend((cursor..cursor + seg.steps).map(|k| {
                (0..passes)
                    .map(|p| steps[p * pass_steps + k].cost as f64)
                    .sum::<f64>()
            }));
        }
        cursor += seg.steps;
        step_done[seg.row] += seg.steps;
    }
    out
}

impl GpuBackend {
    /// Score against obstacles with objects of several pieces on the CPU kernel (the
    /// same batch, loaded there once): the shader sums every obstacle's terms and has no
    /// nearest-piece minimum.
    fn score_pieces(
        &mut self,
        obstacles: &PackedObstacles,
        params: &CostParams,
    ) -> Result<Vec<RowCost>> {
        use crate::cost::CostBackend;
        let batch = self
            .batch
            .clone()
            .ok_or_else(|| Error::Backend("score called before load".into()))?;
        let cpu = match &mut self.pieces {
            Some(c) => c,
            None => {
                let mut c = crate::cost::cpu::CpuBackend::new();
                c.load(batch)?;
                self.pieces.insert(c)
            }
        };
        let costs = cpu.score(obstacles, params)?;
        let t = cpu.timing();
        self.timing.kernel_s = t.kernel_s;
        self.timing.readback_s = 0.0;
        Ok(costs)
    }
}
