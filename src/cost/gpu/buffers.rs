//! The device buffers a backend keeps: the resident batch's chunks, buffers that grow,
//! bind groups, timestamp queries and readback maps.

use super::MAX_IN_FLIGHT;
use crate::error::{Error, Result};

pub(super) struct Segment {
    pub(super) row: usize,
    pub(super) steps: usize,
}

pub(super) struct Chunk {
    pub(super) points: wgpu::Buffer,
    pub(super) step_costs: wgpu::Buffer,
    pub(super) params: wgpu::Buffer,
    pub(super) segments: u32,
    pub(super) steps: u32,
    pub(super) result_offset: u32,
}

pub(super) struct Resident {
    pub(super) rows: usize,
    pub(super) steps: usize,
    pub(super) points: usize,
    pub(super) frames: usize,
    /// The sphere table (at least one entry each: a binding is never empty); padded
    /// to whole uniform tables when `uniform` is set.
    pub(super) spheres: wgpu::Buffer,
    pub(super) frame_spheres: wgpu::Buffer,
    /// The sphere table fits the uniform tables (scores take them when the obstacles
    /// fit too).
    pub(super) uniform: bool,
    /// Spheres per frame.
    pub(super) frame_counts: Vec<u32>,
    pub(super) segments: Vec<Segment>,
    pub(super) chunks: Vec<Chunk>,
}

/// A buffer that grows (never shrinks) as needed: to the next power of two, but never
/// past the adapter's largest buffer.
pub(super) struct Grow {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buf: Option<wgpu::Buffer>,
}

impl Grow {
    pub(super) fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            label,
            usage,
            buf: None,
        }
    }

    /// A buffer of at least `size` bytes (rounded up to 16; a handle to the kept one),
    /// and whether it is new (bind groups that named the old one are stale). `max`: the
    /// adapter's largest buffer (bytes).
    pub(super) fn get(
        &mut self,
        device: &wgpu::Device,
        size: u64,
        max: u64,
    ) -> Result<(wgpu::Buffer, bool)> {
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
pub(super) fn grown_size(size: u64, max: u64) -> std::result::Result<u64, u64> {
    let size = size.max(16).next_multiple_of(16);
    if size > max {
        return Err(size);
    }
    Ok(size.next_power_of_two().min(max - max % 16).max(size))
}

/// A binding of the first `bytes` of `buf` (exactly what the dispatch reads).
pub(super) fn exact(buf: &wgpu::Buffer, bytes: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer: buf,
        offset: 0,
        size: std::num::NonZeroU64::new(bytes.max(16).next_multiple_of(16)),
    })
}

/// A bind group of `pipeline`'s group 0 with `resources` at bindings 0, 1, 2, ...
pub(super) fn bind_group<const N: usize>(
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
pub(super) struct BindCache {
    pub(super) key: (u64, [u64; 4], bool),
    pub(super) sample: wgpu::BindGroup,
}

/// Two GPU timestamps per score (the first kernel's start, the last one's end), made
/// once: the query set, the buffer it resolves into and one per score in flight to
/// read it from.
pub(super) struct Stamps {
    pub(super) set: wgpu::QuerySet,
    pub(super) resolve: wgpu::Buffer,
    pub(super) read: [wgpu::Buffer; MAX_IN_FLIGHT],
    /// Nanoseconds per timestamp tick.
    pub(super) period_ns: f64,
}

impl Stamps {
    /// Bytes of the two resolved timestamps.
    pub(super) const BYTES: u64 = 2 * wgpu::QUERY_SIZE as u64;

    pub(super) fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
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
    pub(super) fn writes(
        &self,
        first: bool,
        last: bool,
    ) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        (first || last).then_some(wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: first.then_some(0),
            end_of_pass_write_index: last.then_some(1),
        })
    }

    /// Seconds between the two stamps, from the mapped staging bytes; `None` when the
    /// device gave a zero or backwards interval (some drivers do across passes).
    pub(super) fn seconds(&self, bytes: &[u8]) -> Option<f64> {
        let t: &[u64] = bytemuck::cast_slice(bytes);
        let (a, b) = (*t.first()?, *t.get(1)?);
        (b > a).then(|| (b - a) as f64 * self.period_ns * 1e-9)
    }
}

/// What a map request reports once the device is polled.
pub(super) type MapDone =
    std::sync::mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>;

/// Ask for the first `bytes` of `buf` to be mapped for reading (done at the next poll).
pub(super) fn map_for_read(buf: &wgpu::Buffer, bytes: u64) -> MapDone {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.slice(..bytes).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    rx
}

/// The mapped first `bytes` of `buf`, after the poll that ran the request `done`; read
/// in place (unmap `buf` after dropping the view).
pub(super) fn mapped(buf: &wgpu::Buffer, bytes: u64, done: MapDone) -> Result<wgpu::BufferView> {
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
