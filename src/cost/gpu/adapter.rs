//! Adapters: which ones there are, which one a score opens (`--adapter`), and the
//! limits that matter here.

use serde::Serialize;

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
    /// Cap on one uniform table (bytes), below [`layout::UNIFORM_TABLE_BYTES`](super::layout::UNIFORM_TABLE_BYTES) and the
    /// adapter's limit; under 256 B, the scene tables stay in storage buffers (tests use
    /// it to take either path).
    pub max_uniform_bytes: Option<u64>,
    /// Cap on one invocation's loop iterations, below the adapter's own
    /// ([`layout::LLVMPIPE_LOOP_ITERATIONS`](super::layout::LLVMPIPE_LOOP_ITERATIONS) on llvmpipe): scores beyond it are split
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

pub(super) fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env())
}

pub(super) fn summary(a: &wgpu::Adapter) -> AdapterSummary {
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

pub(super) fn adapters_sorted() -> Vec<wgpu::Adapter> {
    let mut v = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::all()));
    v.sort_by_key(preference);
    v
}

/// The adapter `opts` asks for (see [`GpuOptions::adapter`]), from `adapters` in order
/// of preference.
pub(super) fn select_adapter(
    adapters: Vec<wgpu::Adapter>,
    opts: &GpuOptions,
) -> Result<wgpu::Adapter> {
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
