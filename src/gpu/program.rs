//! A WGSL module with one bind-group layout shared by its entry points, one pipeline each, and
//! [`Kernel`], the interface a host file declares for it (checked against naga's reflection of
//! the WGSL in `gpu::tests`). Imports only `gpu::device`, `gpu::segments` and `error`.

use super::GpuContext;
use crate::error::Result;

/// How a binding is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bind {
    Uniform,
    Read,
    ReadWrite,
}

/// One WGSL module as its host file binds it: bindings 0, 1, ... of group 0 in order, the entry
/// points, and the `@workgroup_size` of every entry point.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    pub label: &'static str,
    /// The WGSL as compiled (libraries prepended).
    pub source: &'static str,
    pub binds: &'static [Bind],
    pub entries: &'static [&'static str],
    pub workgroup_size: u32,
    /// `size_of` the host's `Params`, the uniform at binding 0.
    pub params_size: usize,
}

/// Bind groups and their workgroup counts, dispatched in order.
pub type Segments = Vec<(wgpu::BindGroup, (u32, u32))>;

pub struct Program {
    layout: wgpu::BindGroupLayout,
    pipelines: Vec<(&'static str, wgpu::ComputePipeline)>,
    label: &'static str,
}

impl Program {
    pub fn new(
        ctx: &GpuContext,
        label: &'static str,
        src: &str,
        bindings: &[Bind],
        entries: &[&'static str],
    ) -> Result<Program> {
        ctx.checked(label, || {
            let module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(label),
                    source: wgpu::ShaderSource::Wgsl(src.into()),
                });
            let layout_entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupLayoutEntry {
                    binding: i as u32,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: match b {
                            Bind::Uniform => wgpu::BufferBindingType::Uniform,
                            Bind::Read => wgpu::BufferBindingType::Storage { read_only: true },
                            Bind::ReadWrite => {
                                wgpu::BufferBindingType::Storage { read_only: false }
                            }
                        },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                })
                .collect();
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(label),
                    entries: &layout_entries,
                });
            let pl = ctx
                .device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(label),
                    bind_group_layouts: &[Some(&layout)],
                    immediate_size: 0,
                });
            let pipelines = entries
                .iter()
                .map(|&e| {
                    let p = ctx
                        .device
                        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                            label: Some(e),
                            layout: Some(&pl),
                            module: &module,
                            entry_point: Some(e),
                            compilation_options: Default::default(),
                            cache: None,
                        });
                    (e, p)
                })
                .collect();
            Program {
                layout,
                pipelines,
                label,
            }
        })
    }

    /// The pipelines of `k`.
    pub fn of(ctx: &GpuContext, k: &Kernel) -> Result<Program> {
        Program::new(ctx, k.label, k.source, k.binds, k.entries)
    }

    pub fn pipeline(&self, entry: &str) -> &wgpu::ComputePipeline {
        &self
            .pipelines
            .iter()
            .find(|(e, _)| *e == entry)
            .unwrap_or_else(|| panic!("{}: no entry point {entry}", self.label))
            .1
    }

    /// A bind group with `buffers` at bindings 0, 1, ...
    pub fn bind(&self, ctx: &GpuContext, buffers: &[&wgpu::Buffer]) -> Result<wgpu::BindGroup> {
        let res: Vec<Res> = buffers.iter().map(|b| Res::Whole(b)).collect();
        self.bind_res(ctx, &res)
    }

    /// A bind group with whole buffers or byte ranges of them at bindings 0, 1, ...
    pub fn bind_res(&self, ctx: &GpuContext, res: &[Res<'_>]) -> Result<wgpu::BindGroup> {
        bind_group(ctx, self.label, &self.layout, res)
    }

    /// Records `entry` once in its own submission and waits for it (tests, `unfold compare`).
    pub fn run_once(
        &self,
        ctx: &GpuContext,
        entry: &str,
        group: &wgpu::BindGroup,
        groups: (u32, u32),
    ) -> Result<()> {
        submit(ctx, self.label, |pass| {
            self.dispatch(pass, entry, group, groups)
        })?;
        ctx.wait(self.label)
    }

    /// Records `entry` once per `(group, workgroups)` segment, in order.
    pub fn dispatch_all(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        entry: &str,
        segments: &[(wgpu::BindGroup, (u32, u32))],
    ) {
        pass.set_pipeline(self.pipeline(entry));
        for (group, groups) in segments {
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
    }

    /// Records `entry` with `group` over `groups` workgroups.
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        entry: &str,
        group: &wgpu::BindGroup,
        groups: (u32, u32),
    ) {
        pass.set_pipeline(self.pipeline(entry));
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(groups.0, groups.1, 1);
    }
}

/// Records one compute pass with `f` and submits it (without waiting).
pub fn submit(
    ctx: &GpuContext,
    label: &str,
    f: impl FnOnce(&mut wgpu::ComputePass<'_>),
) -> Result<()> {
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: None,
        });
        f(&mut pass);
    }
    ctx.checked(label, || ctx.queue.submit([enc.finish()]))?;
    Ok(())
}

/// A binding: a whole buffer, or `(buffer, offset, size)` in bytes.
#[derive(Clone, Copy)]
pub enum Res<'a> {
    Whole(&'a wgpu::Buffer),
    Part(&'a wgpu::Buffer, u64, u64),
}

impl<'a> Res<'a> {
    /// Items `r` of `item_bytes` each of `buf` (see [`super::segments::byte_range`]).
    pub fn items(buf: &'a wgpu::Buffer, r: std::ops::Range<u32>, item_bytes: u64) -> Res<'a> {
        let (off, size) = super::segments::byte_range(r, item_bytes, buf.size());
        Res::Part(buf, off, size)
    }
}

/// A bind group of `res` at bindings 0, 1, ... on `layout`.
pub fn bind_group(
    ctx: &GpuContext,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    res: &[Res<'_>],
) -> Result<wgpu::BindGroup> {
    ctx.checked(label, || {
        let entries: Vec<wgpu::BindGroupEntry> = res
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: match *r {
                    Res::Whole(b) => b.as_entire_binding(),
                    Res::Part(b, offset, size) => {
                        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: b,
                            offset,
                            size: std::num::NonZeroU64::new(size),
                        })
                    }
                },
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    })
}
