//! The GPU path: wgpu device, buffers, and one host file per WGSL kernel group in `shaders/`.
//! Every kernel has a plain-Rust mirror of the same loop in f32 (vello's habit), and
//! `tests/kernels.rs` compares the two on random and real inputs. Built with the `gpu` cargo
//! feature (on by default).
//!
//! Imports nothing itself; its files import each other, `backend` (the system and the
//! `LocalGlobal` trait), `geometry`, `distortion` (the f32 mirrors), `solve` (the multigrid
//! hierarchy) and `error`, never `atlas`, `unwrap` or the CLI.

pub mod arap;
pub mod buffers;
pub mod device;
pub mod fixed;
pub mod gate;
pub mod local_step;
pub mod pcg;
pub mod probe;
pub mod program;
pub mod residual;
pub mod rhs;
pub mod segments;
pub mod spmv;
pub mod triangle_metrics;
pub mod vcycle;
pub mod vcycle_tail;

/// Deprecated path of [`triangle_metrics`] (the kernel's host file before it was renamed).
pub use triangle_metrics as distortion;

pub use device::{GpuContext, software_allowed};

/// WGSL sources of every kernel, by file name, as compiled (libraries such as `fixed.wgsl`
/// prepended; validated by naga in a unit test).
pub const SHADERS: &[(&str, &str)] = &[
    ("local_step.wgsl", local_step::SHADER),
    ("pcg.wgsl", pcg::SHADER),
    ("probe.wgsl", probe::SHADER),
    ("residual.wgsl", residual::SHADER),
    ("rhs.wgsl", rhs::SHADER),
    ("spmv.wgsl", spmv::SHADER),
    ("triangle_metrics.wgsl", triangle_metrics::SHADER),
    ("vcycle.wgsl", vcycle::SHADER),
    ("vcycle_tail.wgsl", vcycle_tail::SHADER),
];

/// The interface of every kernel as its host file binds it (checked against naga's
/// reflection of the WGSL in a unit test).
pub const KERNELS: &[&program::Kernel] = &[
    &local_step::KERNEL,
    &pcg::KERNEL,
    &probe::KERNEL,
    &residual::KERNEL,
    &rhs::KERNEL,
    &spmv::KERNEL,
    &triangle_metrics::KERNEL,
    &vcycle::KERNEL,
    &vcycle_tail::KERNEL,
];

/// WGSL libraries: functions only, prepended to the kernels that use them.
pub const LIBRARIES: &[(&str, &str)] = &[("fixed.wgsl", fixed::SOURCE)];

#[cfg(test)]
mod tests {
    use super::program::Bind;

    /// Each kernel's bind list, entry points, `@workgroup_size` and uniform size as naga reads
    /// them from its WGSL.
    #[test]
    fn every_bind_list_matches_naga_reflection() {
        for k in super::KERNELS {
            let name = k.label;
            let module = naga::front::wgsl::parse_str(k.source)
                .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(k.source)));
            assert!(
                super::SHADERS.iter().any(|(_, s)| *s == k.source),
                "{name}: source not in gpu::SHADERS"
            );
            let mut binds: Vec<(u32, Bind, naga::Handle<naga::Type>)> = module
                .global_variables
                .iter()
                .filter_map(|(_, g)| {
                    let rb = g.binding.as_ref()?;
                    assert_eq!(rb.group, 0, "{name}: {:?} in group {}", g.name, rb.group);
                    let b = match g.space {
                        naga::AddressSpace::Uniform => Bind::Uniform,
                        naga::AddressSpace::Storage { access }
                            if access.contains(naga::StorageAccess::STORE) =>
                        {
                            Bind::ReadWrite
                        }
                        naga::AddressSpace::Storage { .. } => Bind::Read,
                        s => panic!("{name}: {:?} in {s:?}", g.name),
                    };
                    Some((rb.binding, b, g.ty))
                })
                .collect();
            binds.sort_by_key(|b| b.0);
            let reflected: Vec<(u32, Bind)> = binds.iter().map(|b| (b.0, b.1)).collect();
            let host: Vec<(u32, Bind)> = k
                .binds
                .iter()
                .enumerate()
                .map(|(i, b)| (i as u32, *b))
                .collect();
            assert_eq!(host, reflected, "{name}: bind list against the WGSL");
            let ty = binds[0].2;
            assert_eq!(
                module.types[ty].inner.size(module.to_ctx()) as usize,
                k.params_size,
                "{name}: Params size against the WGSL uniform"
            );
            let mut entries: Vec<&str> = module
                .entry_points
                .iter()
                .map(|e| e.name.as_str())
                .collect();
            let mut host_entries = k.entries.to_vec();
            entries.sort();
            host_entries.sort();
            assert_eq!(host_entries, entries, "{name}: entry points");
            for e in &module.entry_points {
                assert_eq!(
                    e.workgroup_size,
                    [k.workgroup_size, 1, 1],
                    "{name}: @workgroup_size of {} against WG",
                    e.name
                );
            }
        }
    }

    /// Every WGSL file parses and validates with naga, adapter or not.
    #[test]
    fn every_shader_validates_with_naga() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
            .collect();
        files.sort();
        assert!(!files.is_empty());
        // Every file parses and validates alone, and every kernel as compiled.
        let sources = files
            .iter()
            .map(|f| {
                let name = f.file_name().unwrap().to_str().unwrap().to_string();
                (name, std::fs::read_to_string(f).unwrap())
            })
            .filter(|(n, _)| super::LIBRARIES.iter().any(|(l, _)| l == n));
        let compiled = super::SHADERS
            .iter()
            .map(|(n, s)| (n.to_string(), s.to_string()));
        for (name, src) in sources.chain(compiled) {
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        }
        // Every file on disk is registered, and the other way round.
        for f in &files {
            let name = f.file_name().unwrap().to_str().unwrap();
            assert!(
                super::SHADERS
                    .iter()
                    .chain(super::LIBRARIES)
                    .any(|(n, _)| *n == name),
                "{name} not in gpu::SHADERS or gpu::LIBRARIES"
            );
        }
        assert_eq!(files.len(), super::SHADERS.len() + super::LIBRARIES.len());
        // Each kernel source ends with its own file (the libraries come first).
        for (name, src) in super::SHADERS {
            let own = std::fs::read_to_string(std::path::Path::new(dir).join(name)).unwrap();
            assert!(
                src.ends_with(&own),
                "{name}: compiled source is not the file"
            );
        }
    }
}
