//! The GPU cost backend (wgpu 30, WGSL in `shaders/`): the same cost as the CPU
//! reference, in f32, for thousands of rows at once.
//!
//! One dispatch per chunk: `sample_cost`, one workgroup per segment (its invocations
//! take the segment's steps in turn, then a pairwise tree in workgroup memory reduces
//! them to one row result). At load, `transpose_poses` puts each chunk's poses in the
//! order `sample_cost` reads (coalesced).
//! A batch is split into chunks that fit the adapter's storage-binding limit; a row
//! too long for one binding is split into segments of steps, recombined here. The
//! device, pipelines and buffers are made once and kept; the batch stays resident, so
//! re-scoring against new obstacles uploads only the planes.

mod adapter;
mod buffers;
pub mod layout;
mod load;
mod open;
mod score;

use std::sync::{Arc, Mutex};
use std::time::Instant;

pub use self::adapter::{AdapterSummary, GpuOptions, list_adapters};
use self::buffers::{BindCache, Grow, MapDone, Resident, Stamps, map_for_read, mapped};
use super::{CollisionIndex, CostBackend, CostParams, RowCost, StageTiming};
use crate::batch::{Batch, PackedObstacles};
use crate::error::{Error, Result};

/// The wgpu backend. Make it once; `load` a batch; `score` it as often as needed.
pub struct GpuBackend {
    summary: AdapterSummary,
    device: wgpu::Device,
    queue: wgpu::Queue,
    sample: wgpu::ComputePipeline,
    /// `sample_cost` with its scene tables in uniform buffers of `uniform_vec4s`
    /// entries ([`layout::sample_cost_uniform_wgsl`]); `None`: storage only.
    sample_uniform: Option<wgpu::ComputePipeline>,
    uniform_vec4s: u32,
    /// The last score read its scene tables from uniform buffers.
    last_uniform: bool,
    /// `sample_cost`'s workgroup size (invocations; one workgroup per segment).
    sample_wg: u32,
    /// The loop iterations the adapter lets one invocation run, where it has a limit
    /// ([`layout::LLVMPIPE_LOOP_ITERATIONS`] on llvmpipe).
    loop_limit: Option<u64>,
    transpose: wgpu::ComputePipeline,
    transpose_wg: u32,
    binding_limit: u64,
    max_dim: u32,
    resident: Option<Resident>,
    planes: Grow,
    ranges: Grow,
    masks: Grow,
    results: Grow,
    /// One readback buffer per score that may be in flight.
    staging: [Grow; MAX_IN_FLIGHT],
    /// The staging buffer the next score reads back into.
    next_slot: usize,
    /// Scores submitted and not yet read back, oldest first.
    in_flight: std::collections::VecDeque<Pending>,
    profile_staging: Grow,
    /// The adapter's largest buffer (bytes).
    max_buffer: u64,
    /// Bumped whenever one of the bound grown buffers is replaced.
    generation: u64,
    /// Per chunk of the resident batch: its bind groups, reused while still valid.
    binds: Vec<Option<BindCache>>,
    errors: Arc<Mutex<Vec<String>>>,
    /// Why the device was lost, once it is (set by wgpu's device-lost callback).
    lost: Arc<Mutex<Option<String>>>,
    /// Timing of the last load and score (see `CostBackend::timing`).
    timing: StageTiming,
    /// Timestamp queries, where the adapter has them.
    stamps: Option<Stamps>,
    /// The loaded batch, and the CPU kernel that scores it against objects of several
    /// pieces (by their nearest piece, which the shader does not take), made when first
    /// needed.
    batch: Option<Arc<Batch>>,
    pieces: Option<crate::cost::cpu::CpuBackend>,
}

/// Scores the GPU backend holds in flight at most ([`GpuBackend::submit`]): while the
/// device runs one, the host reads back, refines and ranks the one before.
pub const MAX_IN_FLIGHT: usize = 2;

/// A score submitted and not yet finished.
enum Pending {
    /// On a batch with nothing for the device to do: its results at once.
    Ready(Vec<RowCost>),
    /// On the device.
    Device(InFlight),
}

/// A score on the device, not yet read back.
struct InFlight {
    submission: wgpu::SubmissionIndex,
    slot: usize,
    staging: wgpu::Buffer,
    res_bytes: u64,
    /// Passes over the frames and obstacles: blocks of row results (and step costs) to
    /// combine.
    passes: usize,
    n_obs: u32,
    /// The step costs' staging buffer and its bytes, when a profile was asked for.
    profile: Option<(wgpu::Buffer, u64)>,
    seg_map: MapDone,
    step_map: Option<MapDone>,
    stamp_map: Option<MapDone>,
    started: Instant,
}

impl std::fmt::Debug for GpuBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuBackend")
            .field("adapter", &self.summary.name)
            .finish()
    }
}

impl GpuBackend {
    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.summary
    }

    /// Whether scores are timed on the device too (timestamp queries; see
    /// [`StageTiming::device_kernel_s`]).
    pub fn has_timestamps(&self) -> bool {
        self.stamps.is_some()
    }

    /// Whether the last score read its scene tables (planes, obstacle ranges, spheres)
    /// from uniform buffers; otherwise from storage buffers, as when they do not fit
    /// [`layout::UNIFORM_TABLE_BYTES`] (or [`GpuOptions::max_uniform_bytes`]).
    pub fn scored_from_uniform_tables(&self) -> bool {
        self.last_uniform
    }

    /// How many passes the last score read back took: 1, but on an adapter with a loop limit
    /// (llvmpipe) where its frames and obstacles were split to stay within it
    /// ([`layout::score_passes`]).
    pub fn score_passes(&self) -> usize {
        self.timing.score_passes.map_or(0, |n| n as usize)
    }

    /// Destroy the device, as a driver reset or a removed GPU would: every later load
    /// and score fails with [`Error::DeviceLost`]. For drills of the fallback (live
    /// re-scoring goes on on the CPU) and their tests.
    pub fn destroy_device(&mut self) {
        self.device.destroy();
        // the callback runs at the next poll; the loss is known from now on
        let _ = self.device.poll(wgpu::PollType::Poll);
        if let Ok(mut l) = self.lost.lock() {
            l.get_or_insert("Destroyed: by destroy_device".into());
        }
    }

    /// The resident poses of chunk `chunk` as the device holds them (kernel order, see
    /// `shaders/transpose_poses.wgsl`), read back: for tests and debugging.
    pub fn resident_poses(&self, chunk: usize) -> Result<Vec<[f32; 4]>> {
        let res = self
            .resident
            .as_ref()
            .ok_or_else(|| Error::Backend("resident_poses called before load".into()))?;
        let c = res.chunks.get(chunk).ok_or_else(|| {
            Error::Invalid(format!(
                "chunk {chunk} of a batch in {} chunks",
                res.chunks.len()
            ))
        })?;
        let bytes = c.points.size();
        let read = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("resident poses readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("resident poses readback"),
            });
        enc.copy_buffer_to_buffer(&c.points, 0, &read, 0, bytes);
        self.queue.submit([enc.finish()]);
        let done = map_for_read(&read, bytes);
        self.wait()?;
        let out = bytemuck::cast_slice(&mapped(&read, bytes, done)?).to_vec();
        read.unmap();
        Ok(out)
    }

    /// Chunks the resident batch was split into (0 before a load).
    pub fn chunks(&self) -> usize {
        self.resident.as_ref().map_or(0, |r| r.chunks.len())
    }

    /// [`Error::DeviceLost`] once the device is lost.
    fn check_lost(&self) -> Result<()> {
        match self.lost.lock().ok().and_then(|l| l.clone()) {
            Some(reason) => Err(Error::DeviceLost {
                adapter: self.summary.name.clone(),
                reason,
            }),
            None => Ok(()),
        }
    }

    fn take_errors(&self) -> Result<()> {
        self.check_lost()?;
        let mut v = self
            .errors
            .lock()
            .map_err(|_| Error::Backend("error log poisoned".into()))?;
        if v.is_empty() {
            return Ok(());
        }
        let msg = v.join("; ");
        v.clear();
        Err(Error::Backend(format!("{}: {msg}", self.summary.name)))
    }

    /// Wait for the device to finish `submission` (and run the map callbacks).
    fn wait_for(&self, submission: wgpu::SubmissionIndex) -> Result<()> {
        let polled = self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: None,
        });
        // a loss explains any poll error
        self.check_lost()?;
        polled.map_err(|e| Error::Backend(format!("{}: {e}", self.summary.name)))?;
        self.take_errors()
    }

    /// Forget every score in flight: wait for the device, unmap their buffers.
    fn drop_in_flight(&mut self) {
        if !self
            .in_flight
            .iter()
            .any(|p| matches!(p, Pending::Device(_)))
        {
            self.in_flight.clear();
            return;
        }
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        for p in self.in_flight.drain(..) {
            let Pending::Device(f) = p else { continue };
            f.staging.unmap();
            if let Some((b, _)) = &f.profile {
                b.unmap();
            }
            if let (Some(s), Some(_)) = (&self.stamps, &f.stamp_map) {
                s.read[f.slot].unmap();
            }
        }
    }

    fn wait(&self) -> Result<()> {
        let polled = self.device.poll(wgpu::PollType::wait_indefinitely());
        // a loss explains any poll error
        self.check_lost()?;
        polled.map_err(|e| Error::Backend(format!("{}: {e}", self.summary.name)))?;
        self.take_errors()
    }

    fn dispatch_dims(&self, workgroups: u32) -> (u32, u32) {
        if workgroups <= self.max_dim {
            (workgroups.max(1), 1)
        } else {
            (self.max_dim, workgroups.div_ceil(self.max_dim))
        }
    }
}

impl CostBackend for GpuBackend {
    fn name(&self) -> String {
        format!(
            "gpu ({}, {}, {})",
            self.summary.name, self.summary.backend, self.summary.device_type
        )
    }

    fn timing(&self) -> StageTiming {
        self.timing
    }

    fn load(&mut self, batch: Arc<Batch>) -> Result<()> {
        self.pieces = None;
        self.batch = Some(batch.clone());
        self.load_resident(batch)
    }

    fn score(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<Vec<RowCost>> {
        if !self.in_flight.is_empty() {
            return Err(Error::Backend(format!(
                "score: {} scores are in flight; finish them first",
                self.in_flight.len()
            )));
        }
        if let Some(empty) = self.submit_or_empty(obstacles, params)? {
            return Ok(empty);
        }
        self.finish()
    }

    fn max_in_flight(&self) -> usize {
        MAX_IN_FLIGHT
    }

    fn submit(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<()> {
        if let Some(empty) = self.submit_or_empty(obstacles, params)? {
            self.in_flight.push_back(Pending::Ready(empty));
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<Vec<RowCost>> {
        match self.in_flight.pop_front() {
            Some(Pending::Ready(results)) => Ok(results),
            Some(Pending::Device(f)) => self.read_back(f),
            None => Err(Error::Backend("finish: no score is in flight".into())),
        }
    }
}
