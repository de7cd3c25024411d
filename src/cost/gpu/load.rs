//! Loading a batch: its sphere tables, its poses split into chunks that fit one
//! binding and transposed on the device into the order `sample_cost` reads.

use std::sync::Arc;
use std::time::Instant;

use wgpu::util::DeviceExt;

use super::GpuBackend;
use super::buffers::{Chunk, Resident, Segment, bind_group};
use super::layout::{Params, StepCost};
use crate::batch::Batch;
use crate::error::{Error, Result};

impl GpuBackend {
    /// Load `batch`: what [`CostBackend::load`](super::CostBackend::load) does here.
    pub(super) fn load_resident(&mut self, batch: Arc<Batch>) -> Result<()> {
        let t = Instant::now();
        self.drop_in_flight();
        self.resident = None;
        self.binds.clear();
        self.check_lost()?;
        crate::cost::reference::check_batch(&batch)?;
        let (rows, steps, frames) = (batch.rows, batch.steps, batch.frames());
        let points = batch.points();
        let mut resident = self.resident_tables(&batch);
        if rows == 0 || steps == 0 || points == 0 {
            self.resident = Some(resident);
            return Ok(());
        }
        let pose_bytes = std::mem::size_of::<crate::batch::PackedPose>();
        let step_bytes = (frames * pose_bytes) as u64;
        if step_bytes > self.binding_limit {
            return Err(Error::Backend(format!(
                "one step of {frames} frame poses ({step_bytes} B) exceeds the adapter's storage binding limit of {} B",
                self.binding_limit
            )));
        }
        let seg_steps = steps.min((self.binding_limit / step_bytes) as usize);
        let per_chunk = (self.binding_limit / (steps as u64 * step_bytes)) as usize;
        let (groups, segments) = segment_groups(rows, steps, frames, seg_steps, per_chunk);
        resident.segments = segments;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let mut result_offset = 0u32;
        for (first, segs, seg_len) in groups {
            resident.chunks.push(self.upload_chunk(
                &batch,
                first,
                (segs, seg_len),
                result_offset,
            )?);
            result_offset += segs as u32;
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Backend(format!(
                "{}: out of GPU memory for the batch: {e}",
                self.summary.name
            )));
        }
        self.wait()?;
        self.resident = Some(resident);
        self.timing.upload_s = t.elapsed().as_secs_f64();
        Ok(())
    }

    /// The batch's sphere tables on the device (in uniform tables where they fit),
    /// with no chunks yet.
    fn resident_tables(&self, batch: &Batch) -> Resident {
        let (rows, steps, points, frames) =
            (batch.rows, batch.steps, batch.points(), batch.frames());
        let one_sphere = [crate::batch::PackedPoint {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            r: 0.0,
        }];
        let one_frame = [crate::batch::FrameSpheres {
            first: 0,
            count: 0,
            _pad0: 0,
            _pad1: 0,
            bound: [0.0; 4],
        }];
        let sphere_data: &[crate::batch::PackedPoint] = if batch.table.spheres.is_empty() {
            &one_sphere
        } else {
            &batch.table.spheres
        };
        let frame_data: &[crate::batch::FrameSpheres] = if batch.table.frames.is_empty() {
            &one_frame
        } else {
            &batch.table.frames
        };
        // in uniform tables where they fit: padded to whole tables
        let table = self.uniform_vec4s as usize * 16;
        let uniform = self.sample_uniform.is_some()
            && sphere_data.len() * 16 <= table
            && frame_data.len() * 32 <= table;
        let (usage, pad) = match uniform {
            true => (
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::UNIFORM,
                table,
            ),
            false => (wgpu::BufferUsages::STORAGE, 0),
        };
        let padded = |bytes: &[u8]| {
            let mut v = bytes.to_vec();
            v.resize(bytes.len().max(pad), 0);
            v
        };
        let spheres = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("body spheres"),
                contents: &padded(bytemuck::cast_slice(sphere_data)),
                usage,
            });
        let frame_spheres = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("frame spheres"),
                contents: &padded(bytemuck::cast_slice(frame_data)),
                usage,
            });
        Resident {
            rows,
            steps,
            points,
            frames,
            spheres,
            frame_spheres,
            uniform,
            frame_counts: batch.table.frames.iter().map(|f| f.count).collect(),
            segments: Vec::new(),
            chunks: Vec::new(),
        }
    }

    /// Upload `segs` segments of `seg_len` steps from the batch's pose entry `first`
    /// and transpose them on the device; their row results start at `result_offset`.
    fn upload_chunk(
        &self,
        batch: &Batch,
        first: usize,
        (segs, seg_len): (usize, usize),
        result_offset: u32,
    ) -> Result<Chunk> {
        let (points, frames) = (batch.points(), batch.frames());
        let n_entries = segs * seg_len * frames;
        let bytes: &[u8] = bytemuck::cast_slice(&batch.poses[first..first + n_entries]);
        // uploaded in the batch's order, transposed on the device into the order
        // sample_cost reads (transpose_poses.wgsl)
        let batch_order = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("frame poses, batch order"),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE,
            });
        let points_buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame poses"),
            size: bytes.len() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let step_costs = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("step costs"),
            size: (segs * seg_len * std::mem::size_of::<StepCost>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let params = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let p = Params {
            segments: segs as u32,
            steps: seg_len as u32,
            points: points as u32,
            n_obstacles: 0,
            delta: 0.0,
            result_offset,
            frames: frames as u32,
            profile: 0,
            obstacles_from: 0,
            obstacles_to: 0,
            frames_from: 0,
            frames_to: frames as u32,
        };
        self.queue.write_buffer(&params, 0, bytemuck::bytes_of(&p));
        let bind = bind_group(
            &self.device,
            "transpose_poses",
            &self.transpose,
            [
                params.as_entire_binding(),
                batch_order.as_entire_binding(),
                points_buf.as_entire_binding(),
            ],
        );
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("transpose poses"),
            });
        {
            let vecs = (n_entries * 3) as u64;
            let (x, y) = self.dispatch_dims(vecs.div_ceil(self.transpose_wg as u64) as u32);
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("transpose_poses"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.transpose);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.queue.submit([enc.finish()]);
        // one batch-order copy alive at a time: it is freed once this pass ran
        drop(batch_order);
        self.wait()?;
        Ok(Chunk {
            points: points_buf,
            step_costs,
            params,
            segments: segs as u32,
            steps: seg_len as u32,
            result_offset,
        })
    }
}

/// The chunks a batch is uploaded in, as (first pose entry, segments, steps per segment),
/// and its segments in order: whole rows, `per_chunk` to a chunk, when a row fits one
/// binding (`seg_steps == steps`), else runs of at most `seg_steps` steps, one to a
/// chunk.
fn segment_groups(
    rows: usize,
    steps: usize,
    frames: usize,
    seg_steps: usize,
    per_chunk: usize,
) -> (Vec<(usize, usize, usize)>, Vec<Segment>) {
    let mut groups = Vec::new();
    let mut segments = Vec::new();
    if seg_steps == steps {
        let per_chunk = per_chunk.max(1);
        let mut r = 0;
        while r < rows {
            let n = per_chunk.min(rows - r);
            groups.push((r * steps * frames, n, steps));
            segments.extend((0..n).map(|k| Segment { row: r + k, steps }));
            r += n;
        }
    } else {
        for r in 0..rows {
            let mut s = 0;
            while s < steps {
                let n = seg_steps.min(steps - s);
                groups.push(((r * steps + s) * frames, 1, n));
                segments.push(Segment { row: r, steps: n });
                s += n;
            }
        }
    }
    (groups, segments)
}
