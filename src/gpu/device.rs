//! Headless GPU device acquisition: one device per process, adapters chosen Vulkan first,
//! limits requested as the adapter offers them, and a timeout on every poll.
//!
//! Imports only `error`.
//!
//! Environment: `WGPU_BACKEND` (wgpu's own: `vulkan`, `gl`, ...), `UNFOLD_GPU_ADAPTER` (a
//! substring of the adapter name to pick), `UNFOLD_ALLOW_SOFTWARE_GPU=1` (let `auto` take
//! software adapters such as lavapipe), `UNFOLD_GPU_TIMEOUT_S` (poll timeout; default 60 s on
//! software adapters, 20 s on hardware).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use crate::error::{GpuError, Result};

/// The shared device and what it is.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pub poll_timeout: Duration,
    lost: Arc<AtomicBool>,
    lost_reason: Arc<Mutex<String>>,
}

/// Is this a software rasteriser (lavapipe/llvmpipe, SwiftShader, WARP)?
pub fn is_software(info: &wgpu::AdapterInfo) -> bool {
    let n = info.name.to_ascii_lowercase();
    info.device_type == wgpu::DeviceType::Cpu
        || ["llvmpipe", "lavapipe", "swiftshader", "softpipe", "warp"]
            .iter()
            .any(|s| n.contains(s))
}

fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let backend = match info.backend {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Metal | wgpu::Backend::Dx12 => 1,
        _ => 2,
    };
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    (kind, backend)
}

/// The variable that lets `--backend auto` take a software adapter.
pub const ALLOW_SOFTWARE_ENV: &str = "UNFOLD_ALLOW_SOFTWARE_GPU";

/// Whether `UNFOLD_ALLOW_SOFTWARE_GPU=1` lets `auto` take a software adapter (the argument of
/// [`GpuContext::shared`] for `--backend auto`).
pub fn software_allowed() -> bool {
    std::env::var(ALLOW_SOFTWARE_ENV).as_deref() == Ok("1")
}

static SHARED: OnceLock<std::result::Result<GpuContext, GpuError>> = OnceLock::new();

impl GpuContext {
    /// The process-wide device, created on first use. `allow_software` only filters: a software
    /// adapter returned earlier for `--backend gpu` is still returned (check [`Self::is_software`]).
    pub fn shared(allow_software: bool) -> Result<&'static GpuContext> {
        let c = SHARED
            .get_or_init(|| GpuContext::create(true))
            .as_ref()
            .map_err(|e| e.clone())?;
        if !allow_software && c.is_software() {
            return Err(GpuError::NoAdapter(format!(
                "only a software adapter is present ({}); set UNFOLD_ALLOW_SOFTWARE_GPU=1 or use --backend gpu to use it",
                c.info.name
            ))
            .into());
        }
        if c.lost.load(Ordering::SeqCst) {
            return Err(GpuError::DeviceLost(
                c.lost_reason.lock().map(|s| s.clone()).unwrap_or_default(),
            )
            .into());
        }
        Ok(c)
    }

    fn create(allow_software: bool) -> std::result::Result<GpuContext, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let filter = std::env::var("UNFOLD_GPU_ADAPTER")
            .ok()
            .map(|s| s.to_ascii_lowercase());
        let names: Vec<String> = adapters
            .iter()
            .map(|a| format!("{} ({:?})", a.get_info().name, a.get_info().backend))
            .collect();
        adapters.retain(|a| {
            let i = a.get_info();
            (allow_software || !is_software(&i))
                && filter
                    .as_ref()
                    .is_none_or(|f| i.name.to_ascii_lowercase().contains(f))
        });
        adapters.sort_by_key(|a| rank(&a.get_info()));
        let Some(adapter) = adapters.into_iter().next() else {
            return Err(GpuError::NoAdapter(if names.is_empty() {
                "wgpu found no adapter (is a Vulkan driver installed? software: apt-get install mesa-vulkan-drivers)".into()
            } else {
                format!("none of {} matched UNFOLD_GPU_ADAPTER", names.join(", "))
            }));
        };
        let info = adapter.get_info();
        // Ask for everything the adapter offers (so large meshes get the largest bindings).
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("unfold"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        let lost = Arc::new(AtomicBool::new(false));
        let lost_reason = Arc::new(Mutex::new(String::new()));
        {
            let (lost, reason) = (lost.clone(), lost_reason.clone());
            device.set_device_lost_callback(move |r, msg| {
                lost.store(true, Ordering::SeqCst);
                if let Ok(mut s) = reason.lock() {
                    *s = format!("{r:?}: {msg}");
                }
            });
        }
        let default_timeout = if is_software(&info) { 60 } else { 20 };
        let secs = std::env::var("UNFOLD_GPU_TIMEOUT_S")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(default_timeout)
            .max(1);
        Ok(GpuContext {
            device,
            queue,
            info,
            limits,
            poll_timeout: Duration::from_secs(secs),
            lost,
            lost_reason,
        })
    }

    pub fn is_software(&self) -> bool {
        is_software(&self.info)
    }

    /// One line naming the adapter.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?}{})",
            self.info.name,
            self.info.backend,
            self.info.device_type,
            if self.info.driver.is_empty() {
                String::new()
            } else {
                format!(", {} {}", self.info.driver, self.info.driver_info)
            }
        )
    }

    /// Blocks until all submitted work is done, or fails after the poll timeout.
    pub fn wait(&self, what: &str) -> Result<()> {
        let r = self.device.poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(self.poll_timeout),
        });
        if self.lost.load(Ordering::SeqCst) {
            return Err(GpuError::DeviceLost(
                self.lost_reason
                    .lock()
                    .map(|s| s.clone())
                    .unwrap_or_default(),
            )
            .into());
        }
        match r {
            Ok(_) => Ok(()),
            Err(wgpu::PollError::Timeout) => Err(GpuError::Timeout {
                seconds: self.poll_timeout.as_secs(),
                what: what.to_string(),
            }
            .into()),
            Err(e) => Err(GpuError::Other(format!("{what}: {e}")).into()),
        }
    }

    /// Runs `f` inside out-of-memory and validation error scopes and turns what they catch into
    /// typed errors.
    pub fn checked<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        if let Some(e) = pollster::block_on(val.pop()) {
            let _ = pollster::block_on(oom.pop());
            return Err(GpuError::Other(format!("{what}: {e}")).into());
        }
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(GpuError::OutOfMemory(format!("{what}: {e}")).into());
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(name: &str, ty: wgpu::DeviceType, backend: wgpu::Backend) -> wgpu::AdapterInfo {
        wgpu::AdapterInfo {
            name: name.into(),
            vendor: 0,
            device: 0,
            device_type: ty,
            device_pci_bus_id: String::new(),
            driver: String::new(),
            driver_info: String::new(),
            backend,
            subgroup_min_size: 0,
            subgroup_max_size: 0,
            transient_saves_memory: None,
            limit_bucket: None,
        }
    }

    #[test]
    fn software_adapters_are_recognised_and_ranked_last() {
        let lvp = info(
            "llvmpipe (LLVM 15.0.6, 256 bits)",
            wgpu::DeviceType::Cpu,
            wgpu::Backend::Vulkan,
        );
        let h100 = info(
            "NVIDIA H100 80GB HBM3",
            wgpu::DeviceType::DiscreteGpu,
            wgpu::Backend::Vulkan,
        );
        let gl = info(
            "NVIDIA H100 80GB HBM3",
            wgpu::DeviceType::DiscreteGpu,
            wgpu::Backend::Gl,
        );
        let igpu = info(
            "Intel UHD",
            wgpu::DeviceType::IntegratedGpu,
            wgpu::Backend::Vulkan,
        );
        assert!(is_software(&lvp));
        assert!(is_software(&info(
            "SwiftShader Device",
            wgpu::DeviceType::Other,
            wgpu::Backend::Vulkan
        )));
        assert!(!is_software(&h100));
        let mut v = [&lvp, &gl, &igpu, &h100];
        v.sort_by_key(|i| rank(i));
        assert_eq!(
            v.map(|i| (i.device_type, i.backend)),
            [h100, gl, igpu, lvp].map(|i| (i.device_type, i.backend))
        );
    }
}
