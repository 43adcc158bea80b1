//! The GPU path: wgpu device, buffers, and one host file per WGSL kernel group in `shaders/`.
//! Every kernel has a plain-Rust mirror of the same loop in f32 (vello's habit), and
//! `tests/kernels.rs` compares the two on random and real inputs.

pub mod arap;
pub mod buffers;
pub mod device;
pub mod distortion;
pub mod fixed;
pub mod local_step;
pub mod pcg;
pub mod program;
pub mod residual;
pub mod rhs;
pub mod segments;
pub mod spmv;

pub use device::GpuContext;

/// WGSL sources of every kernel, by file name, as compiled (libraries such as `fixed.wgsl`
/// prepended; validated by naga in a unit test).
pub const SHADERS: &[(&str, &str)] = &[
    ("distortion.wgsl", distortion::SHADER),
    ("local_step.wgsl", local_step::SHADER),
    ("pcg.wgsl", pcg::SHADER),
    ("residual.wgsl", residual::SHADER),
    ("rhs.wgsl", rhs::SHADER),
    ("spmv.wgsl", spmv::SHADER),
];

/// WGSL libraries: functions only, prepended to the kernels that use them.
pub const LIBRARIES: &[(&str, &str)] = &[("fixed.wgsl", fixed::SOURCE)];

#[cfg(test)]
mod tests {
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
