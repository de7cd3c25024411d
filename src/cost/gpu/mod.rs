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

pub mod layout;

use std::sync::{Arc, Mutex};
use std::time::Instant;

use serde::Serialize;
use wgpu::util::DeviceExt;

use self::layout::{GpuObstacles, NO_DISTANCE, NONE, Params, RowResult, StepCost};
use super::{CollisionIndex, CostBackend, CostParams, RowCost, StageTiming};
use crate::batch::{Batch, PackedObstacles};
use crate::error::{Error, Result};

/// GPU backend options.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// Which adapter: its index in [`list_adapters`] (`"1"`), or the first whose name
    /// contains this text (case-insensitive), optionally with its backend after an `@`
    /// (`"llvmpipe@gl"`, `"@vulkan"`): two adapters of the same name stay selectable.
    pub adapter: Option<String>,
    /// Refuse software adapters (lavapipe, llvmpipe: slower than the CPU backend) when
    /// no adapter is named: what `--backend auto` asks for.
    pub hardware_only: bool,
    /// Cap on one storage binding (bytes), below the adapter's own limit (tests use it
    /// to force chunking).
    pub max_chunk_bytes: Option<u64>,
    /// Cap on one uniform table (bytes), below [`layout::UNIFORM_TABLE_BYTES`] and the
    /// adapter's limit; under 256 B, the scene tables stay in storage buffers (tests use
    /// it to take either path).
    pub max_uniform_bytes: Option<u64>,
    /// Cap on one invocation's loop iterations, below the adapter's own
    /// ([`layout::LLVMPIPE_LOOP_ITERATIONS`] on llvmpipe): scores beyond it are split
    /// into passes over their frames and obstacles (tests use it to force the split on
    /// any adapter).
    pub max_loop_iterations: Option<u64>,
}

/// An adapter and the limits that matter here.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_compute_invocations_per_workgroup: u32,
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env())
}

fn summary(a: &wgpu::Adapter) -> AdapterSummary {
    let info = a.get_info();
    let l = a.limits();
    AdapterSummary {
        name: info.name.clone(),
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        driver: format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_string(),
        max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
        max_buffer_size: l.max_buffer_size,
        max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
        max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
    }
}

/// Preference: discrete, integrated, virtual, then software; Vulkan/Metal/DX12 before GL.
fn preference(a: &wgpu::Adapter) -> (u8, u8) {
    let info = a.get_info();
    let t = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let b = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (t, b)
}

fn adapters_sorted() -> Vec<wgpu::Adapter> {
    let mut v = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::all()));
    v.sort_by_key(preference);
    v
}

/// The adapter `opts` asks for (see [`GpuOptions::adapter`]), from `adapters` in order
/// of preference.
fn select_adapter(adapters: Vec<wgpu::Adapter>, opts: &GpuOptions) -> Result<wgpu::Adapter> {
    let names = || {
        let v: Vec<String> = adapters
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let s = summary(a);
                format!("{i}: {}@{}", s.name, s.backend.to_lowercase())
            })
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    };
    let Some(text) = &opts.adapter else {
        let software = |a: &wgpu::Adapter| a.get_info().device_type == wgpu::DeviceType::Cpu;
        if let Some(i) = adapters
            .iter()
            .position(|a| !(opts.hardware_only && software(a)))
        {
            return Ok(adapters.into_iter().nth(i).expect("index found above"));
        }
        return Err(Error::Backend(if adapters.is_empty() {
            "no GPU adapter found (`postgrasp adapters` lists what wgpu sees)".into()
        } else {
            format!(
                "no hardware GPU adapter, only software ones ({}), which are slower than the \
                 CPU backend; name one with --backend gpu --adapter to use it anyway",
                names()
            )
        }));
    };
    if let Ok(i) = text.trim().parse::<usize>() {
        let n = adapters.len();
        return adapters.into_iter().nth(i).ok_or_else(|| {
            Error::Backend(format!(
                "--adapter {i}: there are {n} adapter(s), numbered from 0 (`postgrasp adapters`)"
            ))
        });
    }
    let t = text.to_lowercase();
    let (name, backend) = match t.split_once('@') {
        Some((n, b)) => (n.trim().to_string(), Some(b.trim().to_string())),
        None => (t.clone(), None),
    };
    let found = adapters.iter().position(|a| {
        let s = summary(a);
        s.name.to_lowercase().contains(&name)
            && backend
                .as_ref()
                .is_none_or(|b| s.backend.to_lowercase() == *b)
    });
    match found {
        Some(i) => Ok(adapters.into_iter().nth(i).expect("index found above")),
        None => Err(Error::Backend(format!(
            "no GPU adapter named like '{text}' (adapters: {})",
            names()
        ))),
    }
}

/// Every adapter wgpu finds, in order of preference.
pub fn list_adapters() -> Vec<AdapterSummary> {
    adapters_sorted().iter().map(summary).collect()
}

struct Segment {
    row: usize,
    steps: usize,
}

struct Chunk {
    points: wgpu::Buffer,
    step_costs: wgpu::Buffer,
    params: wgpu::Buffer,
    segments: u32,
    steps: u32,
    result_offset: u32,
}

struct Resident {
    rows: usize,
    steps: usize,
    points: usize,
    frames: usize,
    /// The sphere table (at least one entry each: a binding is never empty); padded
    /// to whole uniform tables when `uniform` is set.
    spheres: wgpu::Buffer,
    frame_spheres: wgpu::Buffer,
    /// The sphere table fits the uniform tables (scores take them when the obstacles
    /// fit too).
    uniform: bool,
    /// Spheres per frame.
    frame_counts: Vec<u32>,
    segments: Vec<Segment>,
    chunks: Vec<Chunk>,
}

/// A buffer that grows (never shrinks) as needed: to the next power of two, but never
/// past the adapter's largest buffer.
struct Grow {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buf: Option<wgpu::Buffer>,
}

impl Grow {
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            label,
            usage,
            buf: None,
        }
    }

    /// A buffer of at least `size` bytes (rounded up to 16; a handle to the kept one),
    /// and whether it is new (bind groups that named the old one are stale). `max`: the
    /// adapter's largest buffer (bytes).
    fn get(&mut self, device: &wgpu::Device, size: u64, max: u64) -> Result<(wgpu::Buffer, bool)> {
        let size = size.max(16).next_multiple_of(16);
        let fresh = self.buf.as_ref().is_none_or(|b| b.size() < size);
        if fresh {
            let grown = grown_size(size, max).map_err(|need| {
                Error::Backend(format!(
                    "the {} need {need} B, more than the adapter's largest buffer ({max} B)",
                    self.label
                ))
            })?;
            self.buf = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: grown,
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        Ok((self.buf.clone().expect("just created"), fresh))
    }
}

/// The bytes to allocate for a request of `size`: `size` rounded up to 16, then to the
/// next power of two, but never past `max` (the adapter's largest buffer, so that a
/// 1.1 GiB request does not ask for 2 GiB of a 2047 MiB limit). `Err(size)` when
/// even `size` is too big.
fn grown_size(size: u64, max: u64) -> std::result::Result<u64, u64> {
    let size = size.max(16).next_multiple_of(16);
    if size > max {
        return Err(size);
    }
    Ok(size.next_power_of_two().min(max - max % 16).max(size))
}

/// A binding of the first `bytes` of `buf` (exactly what the dispatch reads).
fn exact(buf: &wgpu::Buffer, bytes: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer: buf,
        offset: 0,
        size: std::num::NonZeroU64::new(bytes.max(16).next_multiple_of(16)),
    })
}

/// A bind group of `pipeline`'s group 0 with `resources` at bindings 0, 1, 2, ...
fn bind_group<const N: usize>(
    device: &wgpu::Device,
    label: &str,
    pipeline: &wgpu::ComputePipeline,
    resources: [wgpu::BindingResource<'_>; N],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = resources
        .into_iter()
        .enumerate()
        .map(|(i, resource)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource,
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// One chunk's bind groups and what they were made for: the generation of the grown
/// buffers and the bytes bound of each.
struct BindCache {
    key: (u64, [u64; 4], bool),
    sample: wgpu::BindGroup,
}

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

/// Two GPU timestamps per score (the first kernel's start, the last one's end), made
/// once: the query set, the buffer it resolves into and one per score in flight to
/// read it from.
struct Stamps {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: [wgpu::Buffer; MAX_IN_FLIGHT],
    /// Nanoseconds per timestamp tick.
    period_ns: f64,
}

impl Stamps {
    /// Bytes of the two resolved timestamps.
    const BYTES: u64 = 2 * wgpu::QUERY_SIZE as u64;

    fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        Stamps {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("kernel timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("kernel timestamps resolved"),
                size: Self::BYTES,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            read: ["kernel timestamps staging A", "kernel timestamps staging B"].map(|label| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: Self::BYTES,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            }),
            period_ns: queue.get_timestamp_period() as f64,
        }
    }

    /// The writes for a pass: the start of the first, the end of the last.
    fn writes(&self, first: bool, last: bool) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        (first || last).then_some(wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: first.then_some(0),
            end_of_pass_write_index: last.then_some(1),
        })
    }

    /// Seconds between the two stamps, from the mapped staging bytes; `None` when the
    /// device gave a zero or backwards interval (some drivers do across passes).
    fn seconds(&self, bytes: &[u8]) -> Option<f64> {
        let t: &[u64] = bytemuck::cast_slice(bytes);
        let (a, b) = (*t.first()?, *t.get(1)?);
        (b > a).then(|| (b - a) as f64 * self.period_ns * 1e-9)
    }
}

impl std::fmt::Debug for GpuBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuBackend")
            .field("adapter", &self.summary.name)
            .finish()
    }
}

fn layout_entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

const RO: wgpu::BufferBindingType = wgpu::BufferBindingType::Storage { read_only: true };
const RW: wgpu::BufferBindingType = wgpu::BufferBindingType::Storage { read_only: false };
const UNIFORM: wgpu::BufferBindingType = wgpu::BufferBindingType::Uniform;

impl GpuBackend {
    /// Open the preferred adapter (or the one named in `opts`) and build the pipelines.
    /// Fails clearly when there is no adapter.
    pub fn new(opts: &GpuOptions) -> Result<Self> {
        let adapter = select_adapter(adapters_sorted(), opts)?;
        let summary = summary(&adapter);
        let loop_limit = summary
            .name
            .to_lowercase()
            .contains("llvmpipe")
            .then_some(layout::LLVMPIPE_LOOP_ITERATIONS);
        let loop_limit = match (loop_limit, opts.max_loop_iterations) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let limits = adapter.limits();
        // timestamps where the adapter has them: `bench` reports the device's own time
        let features = adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("postgrasp device"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| Error::Backend(format!("{}: cannot open a device: {e}", summary.name)))?;
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        {
            let errors = errors.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut v) = errors.lock() {
                    v.push(e.to_string());
                }
            }));
        }
        let lost: Arc<Mutex<Option<String>>> = Arc::default();
        {
            let lost = lost.clone();
            device.set_device_lost_callback(move |reason, msg| {
                if let Ok(mut l) = lost.lock() {
                    l.get_or_insert(format!("{reason:?}: {msg}"));
                }
            });
        }
        let transpose_wg =
            layout::workgroup_size(layout::TRANSPOSE_POSES_WGSL).map_err(Error::Backend)?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let make = |label: &'static str, src: &str, entries: &[wgpu::BindGroupLayoutEntry]| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            });
            let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            });
            let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(&bgl)],
                immediate_size: 0,
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pl),
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let sample = make(
            "sample_cost",
            layout::SAMPLE_COST_WGSL,
            &[
                layout_entry(0, UNIFORM),
                layout_entry(1, RO),
                layout_entry(2, RO),
                layout_entry(3, RO),
                layout_entry(4, RW),
                layout_entry(5, RO),
                layout_entry(6, RO),
                layout_entry(7, RO),
                layout_entry(8, RW),
            ],
        );
        // the scene tables in uniform buffers, where whole 256 B tables at least fit
        let uniform_bytes = layout::UNIFORM_TABLE_BYTES
            .min(limits.max_uniform_buffer_binding_size as u64)
            .min(opts.max_uniform_bytes.unwrap_or(u64::MAX));
        let uniform_vec4s = if uniform_bytes >= 256 {
            (uniform_bytes / 32 * 2) as u32
        } else {
            0
        };
        let sample_uniform = match uniform_vec4s {
            0 => None,
            n => {
                let src = layout::sample_cost_uniform_wgsl(n).map_err(Error::Backend)?;
                Some(make(
                    "sample_cost (uniform tables)",
                    &src,
                    &[
                        layout_entry(0, UNIFORM),
                        layout_entry(1, RO),
                        layout_entry(2, UNIFORM),
                        layout_entry(3, UNIFORM),
                        layout_entry(4, RW),
                        layout_entry(5, RO),
                        layout_entry(6, UNIFORM),
                        layout_entry(7, UNIFORM),
                        layout_entry(8, RW),
                    ],
                ))
            }
        };
        let transpose = make(
            "transpose_poses",
            layout::TRANSPOSE_POSES_WGSL,
            &[
                layout_entry(0, UNIFORM),
                layout_entry(1, RO),
                layout_entry(2, RW),
            ],
        );
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Backend(format!(
                "{}: shader pipelines do not build: {e}",
                summary.name
            )));
        }
        let mut binding_limit = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        if let Some(cap) = opts.max_chunk_bytes {
            binding_limit = binding_limit.min(cap.max(16));
        }
        binding_limit -= binding_limit % 16;
        let rw_src = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
        let ro_dst = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let table_dst = ro_dst | wgpu::BufferUsages::UNIFORM;
        let map = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
        let stamps = features
            .contains(wgpu::Features::TIMESTAMP_QUERY)
            .then(|| Stamps::new(&device, &queue));
        Ok(Self {
            summary,
            device,
            queue,
            sample,
            sample_uniform,
            uniform_vec4s,
            last_uniform: false,
            sample_wg: layout::workgroup_size(layout::SAMPLE_COST_WGSL).map_err(Error::Backend)?,
            loop_limit,
            transpose,
            transpose_wg,
            binding_limit,
            max_dim: limits.max_compute_workgroups_per_dimension.max(1),
            resident: None,
            planes: Grow::new("planes", table_dst),
            ranges: Grow::new("obstacle ranges", table_dst),
            masks: Grow::new("allowed-contact masks", ro_dst),
            results: Grow::new("row results", rw_src),
            staging: [
                Grow::new("row results staging A", map),
                Grow::new("row results staging B", map),
            ],
            next_slot: 0,
            in_flight: std::collections::VecDeque::new(),
            profile_staging: Grow::new("step costs staging", map),
            max_buffer: limits.max_buffer_size,
            generation: 0,
            binds: Vec::new(),
            errors,
            lost,
            timing: StageTiming::default(),
            stamps,
        })
    }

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
        let t = Instant::now();
        self.drop_in_flight();
        self.resident = None;
        self.binds.clear();
        self.check_lost()?;
        super::reference::check_batch(&batch)?;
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
        let mut resident = Resident {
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
        };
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
        // segments: whole rows when a row fits one binding, else runs of steps
        let seg_steps = steps.min((self.binding_limit / step_bytes) as usize);
        let mut groups: Vec<(usize, usize, usize)> = Vec::new(); // (first entry, segments, steps per segment)
        if seg_steps == steps {
            let per_chunk = ((self.binding_limit / (steps as u64 * step_bytes)) as usize).max(1);
            let mut r = 0;
            while r < rows {
                let n = per_chunk.min(rows - r);
                groups.push((r * steps * frames, n, steps));
                for k in 0..n {
                    resident.segments.push(Segment { row: r + k, steps });
                }
                r += n;
            }
        } else {
            for r in 0..rows {
                let mut s = 0;
                while s < steps {
                    let n = seg_steps.min(steps - s);
                    groups.push(((r * steps + s) * frames, 1, n));
                    resident.segments.push(Segment { row: r, steps: n });
                    s += n;
                }
            }
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let mut result_offset = 0u32;
        for (first, segs, seg_len) in groups {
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
            resident.chunks.push(Chunk {
                points: points_buf,
                step_costs,
                params,
                segments: segs as u32,
                steps: seg_len as u32,
                result_offset,
            });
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

impl GpuBackend {
    /// Encode and submit one score (its readback mapped, not waited for) and queue it
    /// in flight; `Some` instead, with the results at once, when the batch has no
    /// chunks (nothing for the device to do).
    fn submit_or_empty(
        &mut self,
        obstacles: &PackedObstacles,
        params: &CostParams,
    ) -> Result<Option<Vec<RowCost>>> {
        if self.in_flight.len() >= MAX_IN_FLIGHT {
            return Err(Error::Backend(format!(
                "submit: {MAX_IN_FLIGHT} scores are already in flight; finish one first"
            )));
        }
        if params.profile && !self.in_flight.is_empty()
            || self
                .in_flight
                .iter()
                .any(|p| matches!(p, Pending::Device(f) if f.profile.is_some()))
        {
            return Err(Error::Backend(
                "submit: a score with a profile is scored alone (finish the others first)".into(),
            ));
        }
        let res = self
            .resident
            .as_ref()
            .ok_or_else(|| Error::Backend("score called before load".into()))?;
        self.check_lost()?;
        super::reference::check_obstacles(obstacles, res.points)?;
        let n_obs = obstacles.len() as u32;
        if res.chunks.is_empty() {
            let empty = RowCost {
                cost: 0.0,
                colliding_samples: 0,
                min_clearance: f64::INFINITY,
                first_collision: None,
                profile: params.profile.then(|| vec![0.0; res.steps]),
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
        let steps = res.chunks.iter().map(|c| c.steps).max().unwrap_or(0);
        let steps = steps.div_ceil(self.sample_wg.max(1)) as u64;
        let passes = layout::score_passes(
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
        })?;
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
        let plane_bytes = (gpu_obstacles.planes.len() * 16) as u64;
        let range_bytes = (gpu_obstacles.ranges.len() * 16) as u64;
        // the scene tables in uniform buffers when all of them fit: a uniform binding is
        // the whole table
        let table = self.uniform_vec4s as u64 * 16;
        let uniform = res.uniform && plane_bytes <= table && range_bytes <= table;
        self.last_uniform = uniform;
        let (plane_bytes, range_bytes) = match uniform {
            true => (table, table),
            false => (plane_bytes, range_bytes),
        };
        // at least one word: a binding is never empty
        let mask_words: &[u32] = if obstacles.masks.is_empty() {
            &[0]
        } else {
            &obstacles.masks
        };
        let mask_bytes = (mask_words.len() * 4) as u64;
        let (planes, new_planes) = self.planes.get(&self.device, plane_bytes, max)?;
        let (ranges, new_ranges) = self.ranges.get(&self.device, range_bytes, max)?;
        let (masks, new_masks) = self.masks.get(&self.device, mask_bytes, max)?;
        let (results, new_results) = self.results.get(&self.device, res_bytes, max)?;
        let (staging, _) = self.staging[slot].get(&self.device, res_bytes, max)?;
        if new_planes || new_ranges || new_masks || new_results {
            self.generation += 1;
        }
        self.queue
            .write_buffer(&masks, 0, bytemuck::cast_slice(mask_words));
        if !gpu_obstacles.planes.is_empty() {
            self.queue
                .write_buffer(&planes, 0, bytemuck::cast_slice(&gpu_obstacles.planes));
        }
        if !gpu_obstacles.ranges.is_empty() {
            self.queue
                .write_buffer(&ranges, 0, bytemuck::cast_slice(&gpu_obstacles.ranges));
        }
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

    /// Wait for the score `f` and read its results back (its staging buffers are
    /// unmapped on every path, errors included, so they can be mapped again).
    fn read_back(&mut self, f: InFlight) -> Result<Vec<RowCost>> {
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
        let params_profile = profile_staging.is_some();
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
            // segments back into rows, in step order
            let mut out: Vec<RowCost> = (0..res.rows)
                .map(|_| RowCost {
                    cost: 0.0,
                    colliding_samples: 0,
                    min_clearance: f64::INFINITY,
                    first_collision: None,
                    profile: params_profile.then(|| Vec::with_capacity(res.steps)),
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
            Ok(out)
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

/// What a map request reports once the device is polled.
type MapDone = std::sync::mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>;

/// Ask for the first `bytes` of `buf` to be mapped for reading (done at the next poll).
fn map_for_read(buf: &wgpu::Buffer, bytes: u64) -> MapDone {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.slice(..bytes).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    rx
}

/// The mapped first `bytes` of `buf`, after the poll that ran the request `done`; read
/// in place (unmap `buf` after dropping the view).
fn mapped(buf: &wgpu::Buffer, bytes: u64, done: MapDone) -> Result<wgpu::BufferView> {
    done.recv()
        .map_err(|_| Error::Backend("readback: the map callback never ran".into()))?
        .map_err(|e| Error::Backend(format!("readback: {e}")))?;
    buf.slice(..bytes)
        .get_mapped_range()
        .map_err(|e| Error::Backend(format!("readback: {e}")))
}

#[cfg(test)]
mod tests {
    use super::grown_size;

    #[test]
    fn buffers_grow_by_powers_of_two_but_never_past_the_adapters_limit() {
        let mib = 1u64 << 20;
        let max = 2047 * mib; // lavapipe's
        assert_eq!(grown_size(1, max), Ok(16));
        assert_eq!(grown_size(100, max), Ok(128));
        assert_eq!(grown_size(600 * mib, max), Ok(1024 * mib));
        // a power of two would be 2048 MiB: the limit instead
        assert_eq!(grown_size(1100 * mib, max), Ok(2047 * mib));
        assert_eq!(grown_size(2047 * mib, max), Ok(2047 * mib));
        assert_eq!(grown_size(2047 * mib + 1, max), Err(2047 * mib + 16));
        // an odd limit still gives a multiple of 16 that holds the request
        let odd = 1000 * mib + 7;
        let got = grown_size(900 * mib, odd).unwrap();
        assert!(got.is_multiple_of(16) && got >= 900 * mib && got <= odd);
    }
}
