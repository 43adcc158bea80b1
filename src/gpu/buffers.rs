//! Storage, uniform and readback buffers.
//!
//! Imports only `gpu::device` (through `super::GpuContext`) and `error`.

use wgpu::util::DeviceExt;

use super::GpuContext;
use crate::error::{GpuError, Result};

/// A storage buffer holding `data` (at least 16 bytes, so empty inputs still bind); fails with
/// a typed error when it exceeds the adapter's largest buffer. (Buffers larger than the largest
/// storage *binding* are bound a range at a time: [`super::segments`].)
pub fn storage<T: bytemuck::Pod>(
    ctx: &GpuContext,
    label: &str,
    data: &[T],
) -> Result<wgpu::Buffer> {
    storage_for(ctx, label, data, wgpu::BufferUsages::empty())
}

/// As [`storage`], also usable as the arguments of indirect dispatches.
pub fn indirect<T: bytemuck::Pod>(
    ctx: &GpuContext,
    label: &str,
    data: &[T],
) -> Result<wgpu::Buffer> {
    storage_for(ctx, label, data, wgpu::BufferUsages::INDIRECT)
}

fn storage_for<T: bytemuck::Pod>(
    ctx: &GpuContext,
    label: &str,
    data: &[T],
    extra: wgpu::BufferUsages,
) -> Result<wgpu::Buffer> {
    let bytes: &[u8] = bytemuck::cast_slice(data);
    let max = ctx.limits.max_buffer_size;
    if bytes.len() as u64 > max {
        return Err(GpuError::OutOfMemory(format!(
            "{label}: {} bytes exceed the adapter's largest buffer ({max} bytes)",
            bytes.len()
        ))
        .into());
    }
    let mut padded;
    let contents = if bytes.len() < 16 {
        padded = bytes.to_vec();
        padded.resize(16, 0);
        &padded[..]
    } else {
        bytes
    };
    ctx.checked(label, || {
        ctx.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST
                    | extra,
            })
    })
}

/// A zeroed storage buffer of `count` elements of `T`.
pub fn storage_zeroed<T: bytemuck::Pod + bytemuck::Zeroable>(
    ctx: &GpuContext,
    label: &str,
    count: usize,
) -> Result<wgpu::Buffer> {
    let size = ((count * std::mem::size_of::<T>()) as u64).max(16);
    let max = ctx.limits.max_buffer_size;
    if size > max {
        return Err(GpuError::OutOfMemory(format!(
            "{label}: {size} bytes exceed the adapter's largest buffer ({max} bytes)"
        ))
        .into());
    }
    // wgpu zero-initialises new buffers.
    ctx.checked(label, || {
        ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    })
}

/// A uniform buffer holding `value`.
pub fn uniform<T: bytemuck::Pod>(ctx: &GpuContext, label: &str, value: &T) -> Result<wgpu::Buffer> {
    ctx.checked(label, || {
        ctx.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::bytes_of(value),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    })
}

/// Copies the first `count` elements of `buf` back to the host (waits, with the poll timeout).
pub fn read<T: bytemuck::Pod>(
    ctx: &GpuContext,
    buf: &wgpu::Buffer,
    count: usize,
) -> Result<Vec<T>> {
    let size = (count * std::mem::size_of::<T>()) as u64;
    if size == 0 {
        return Ok(Vec::new());
    }
    let staging = ctx.checked("readback buffer", || {
        ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    })?;
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback"),
        });
    enc.copy_buffer_to_buffer(buf, 0, &staging, 0, size);
    ctx.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait("readback")?;
    match rx.recv_timeout(ctx.poll_timeout) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => {
            return Err(GpuError::Other(format!("mapping the readback buffer: {e}")).into());
        }
        Err(_) => {
            return Err(GpuError::Timeout {
                seconds: ctx.poll_timeout.as_secs(),
                what: "readback map".into(),
            }
            .into());
        }
    }
    let out = {
        let view = staging
            .slice(..)
            .get_mapped_range()
            .map_err(|e| GpuError::Other(format!("readback range: {e}")))?;
        bytemuck::cast_slice::<u8, T>(&view).to_vec()
    };
    staging.unmap();
    Ok(out)
}

/// Workgroup counts for `n` invocations of `size` each, folded into 2D when `n` exceeds the
/// per-dimension limit; shaders recover the linear index as `x + y · (nx · size)`.
pub fn dispatch_size(ctx: &GpuContext, n: u32, size: u32) -> (u32, u32) {
    let groups = n.div_ceil(size).max(1);
    let max = ctx.limits.max_compute_workgroups_per_dimension.max(1);
    if groups <= max {
        (groups, 1)
    } else {
        (max, groups.div_ceil(max))
    }
}
