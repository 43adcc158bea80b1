//! Indirect dispatch arguments that a solve's status opens and shuts, [`Gate`]: slot `k`
//! holds `(x_k, y_k, 1)` workgroups while the CG runs and `(0, y_k, 1)` once a reduction of
//! `pcg.wgsl` has found it converged, so the rest of the iterations recorded in that submit
//! run no workgroup (they read and write nothing; only their launch remains). The live slots
//! come first, then the full sizes they are restored from (`pcg.wgsl`'s `set_gate`).
//! Imports only `gpu::buffers`, `gpu::program` and `error`.

use super::GpuContext;
use super::buffers;
use super::program::Program;
use crate::error::Result;

/// The live slots as the device holds them and their full sizes, `(x, y)` workgroups each.
pub type GateState = (Vec<(u32, u32)>, Vec<(u32, u32)>);

pub struct Gate {
    pub buffer: wgpu::Buffer,
    slots: Vec<(u32, u32)>,
}

impl Gate {
    /// One slot per distinct workgroup count in `sizes`, open.
    pub fn new(ctx: &GpuContext, sizes: impl IntoIterator<Item = (u32, u32)>) -> Result<Gate> {
        let mut slots: Vec<(u32, u32)> = Vec::new();
        for s in sizes {
            if !slots.contains(&s) {
                slots.push(s);
            }
        }
        let args: Vec<[u32; 4]> = slots.iter().map(|&(x, y)| [x, y, 1, 0]).collect();
        let both: Vec<[u32; 4]> = args.iter().chain(&args).copied().collect();
        let buffer = buffers::indirect(ctx, "gate", &both)?;
        Ok(Gate { buffer, slots })
    }

    /// Slots (live and full: the buffer holds twice as many).
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Byte offset of the live slot for `groups`.
    fn offset(&self, groups: (u32, u32)) -> Option<u64> {
        self.slots
            .iter()
            .position(|&s| s == groups)
            .map(|k| 16 * k as u64)
    }

    /// Records `entry` with `group` over `groups` workgroups while the gate is open and none once
    /// it is shut (directly where `groups` has no slot).
    pub fn dispatch(
        &self,
        program: &Program,
        pass: &mut wgpu::ComputePass<'_>,
        entry: &str,
        group: &wgpu::BindGroup,
        groups: (u32, u32),
    ) {
        match self.offset(groups) {
            Some(off) => {
                pass.set_pipeline(program.pipeline(entry));
                pass.set_bind_group(0, group, &[]);
                pass.dispatch_workgroups_indirect(&self.buffer, off);
            }
            None => program.dispatch(pass, entry, group, groups),
        }
    }

    /// The live slots as the device holds them (tests): `(x, y)` per slot.
    pub fn read(&self, ctx: &GpuContext) -> Result<Vec<(u32, u32)>> {
        let v = buffers::read::<[u32; 4]>(ctx, &self.buffer, self.slots.len())?;
        Ok(v.iter().map(|a| (a[0], a[1])).collect())
    }

    /// The full sizes, in slot order.
    pub fn sizes(&self) -> &[(u32, u32)] {
        &self.slots
    }
}
