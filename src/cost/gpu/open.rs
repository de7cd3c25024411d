//! Opening a backend: the device, its error and loss callbacks, and the pipelines.

use std::sync::{Arc, Mutex};

use super::adapter::{adapters_sorted, select_adapter, summary};
use super::buffers::{Grow, Stamps};
use super::{GpuBackend, GpuOptions, StageTiming, layout};
use crate::error::{Error, Result};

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
            batch: None,
            pieces: None,
        })
    }
}
