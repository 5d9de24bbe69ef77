use std::fmt;
use std::str::FromStr;

/// Which adapter to run on, as given by `--adapter`.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum AdapterChoice {
    /// A hardware GPU if there is one, otherwise a software rasterizer.
    #[default]
    Auto,
    /// Only a hardware GPU (discrete, integrated or virtual).
    Gpu,
    /// Only a CPU adapter (lavapipe over Vulkan, or llvmpipe over GL).
    Cpu,
    /// The first adapter whose name contains this text (case-insensitive).
    Name(String),
}

impl FromStr for AdapterChoice {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "auto" => AdapterChoice::Auto,
            "gpu" => AdapterChoice::Gpu,
            "cpu" => AdapterChoice::Cpu,
            _ => AdapterChoice::Name(s.to_string()),
        })
    }
}

impl fmt::Display for AdapterChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AdapterChoice::Auto => f.write_str("auto"),
            AdapterChoice::Gpu => f.write_str("gpu"),
            AdapterChoice::Cpu => f.write_str("cpu"),
            AdapterChoice::Name(n) => write!(f, "{n}"),
        }
    }
}

/// Failures to get a device.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter matched the choice.
    #[error(
        "no {choice} graphics adapter found (adapters seen: {seen}). On a machine without a GPU, install \
         Mesa's software drivers: `apt-get install -y mesa-vulkan-drivers` (Vulkan lavapipe) or \
         `libgl1-mesa-dri` (GL llvmpipe), then pick one with --adapter cpu"
    )]
    NoAdapter { choice: String, seen: String },
    /// The adapter refused the device request.
    #[error("adapter `{adapter}` refused a device: {source}")]
    Device {
        adapter: String,
        #[source]
        source: wgpu::RequestDeviceError,
    },
}

/// A headless device and queue, with what the adapter can do.
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// Why the device was lost, once it is (set by wgpu's device-lost callback).
    lost: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    /// The first device error no error scope caught, until [`GpuContext::take_uncaptured`].
    uncaptured: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.info.name)
            .field("backend", &self.info.backend)
            .finish()
    }
}

/// Optional features lightprop uses when present.
const WANTED: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY
    .union(wgpu::Features::FLOAT32_FILTERABLE)
    .union(wgpu::Features::TEXTURE_FORMAT_16BIT_NORM)
    // Semi-transparent polygons multiply into an Rgba32Float light buffer.
    .union(wgpu::Features::FLOAT32_BLENDABLE);

fn is_hardware(t: wgpu::DeviceType) -> bool {
    matches!(
        t,
        wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu
    )
}

/// Rank adapters for `auto`: hardware first (discrete best), then CPU adapters with Vulkan
/// (lavapipe) before GL (llvmpipe).
fn rank(info: &wgpu::AdapterInfo) -> u32 {
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let backend = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    kind * 2 + backend
}

impl GpuContext {
    /// Open a device on the chosen adapter.
    pub fn new(choice: &AdapterChoice) -> Result<GpuContext, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Self::with_instance(instance, choice, None)
    }

    /// Open a device on the chosen adapter of `instance`; with `surface`, only adapters that
    /// can present to it are chosen (the viewer's window).
    pub fn with_instance(
        instance: wgpu::Instance,
        choice: &AdapterChoice,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<GpuContext, GpuError> {
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let seen = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
            })
            .collect::<Vec<_>>()
            .join("; ");
        adapters.retain(|a| {
            if surface.is_some_and(|s| !a.is_surface_supported(s)) {
                return false;
            }
            let i = a.get_info();
            match choice {
                AdapterChoice::Auto => true,
                AdapterChoice::Gpu => is_hardware(i.device_type),
                AdapterChoice::Cpu => i.device_type == wgpu::DeviceType::Cpu,
                AdapterChoice::Name(n) => i.name.to_lowercase().contains(&n.to_lowercase()),
            }
        });
        adapters.sort_by_key(|a| rank(&a.get_info()));
        let adapter = adapters
            .into_iter()
            .next()
            .ok_or_else(|| GpuError::NoAdapter {
                choice: choice.to_string(),
                seen: if seen.is_empty() { "none".into() } else { seen },
            })?;
        let info = adapter.get_info();
        let features = adapter.features() & WANTED;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("lightprop"),
            required_features: features,
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|source| GpuError::Device {
            adapter: info.name.clone(),
            source,
        })?;
        log::info!(
            "adapter: {} ({:?}, {:?})",
            info.name,
            info.backend,
            info.device_type
        );
        let lost = std::sync::Arc::new(std::sync::Mutex::new(None));
        let record = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut l) = record.lock() {
                *l = Some(format!("{reason:?}: {message}"));
            }
        });
        // wgpu's default handler panics on an error no scope caught (an allocation that
        // fails outside one, say). Kept instead, for the render to report
        // (`take_uncaptured`): lightprop's device work runs in error scopes, so one here is
        // a gap to close, not a crash.
        let uncaptured = std::sync::Arc::new(std::sync::Mutex::new(None));
        let keep = uncaptured.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            log::error!("device error outside an error scope: {e}");
            if let Ok(mut u) = keep.lock() {
                u.get_or_insert_with(|| e.to_string());
            }
        }));
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            info,
            lost,
            uncaptured,
        })
    }

    /// The first device error that no error scope caught since the last call, if any.
    pub fn take_uncaptured(&self) -> Option<String> {
        self.uncaptured.lock().ok().and_then(|mut u| u.take())
    }

    /// Why the device was lost (driver reset, destroyed, out of memory), if it was.
    pub fn lost(&self) -> Option<String> {
        self.lost.lock().ok().and_then(|l| l.clone())
    }

    /// One line naming the adapter, its backend and type.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// Whether a feature was granted.
    pub fn has(&self, f: wgpu::Features) -> bool {
        self.device.features().contains(f)
    }
}

/// Out-of-memory and validation error scopes pushed on a device, popped by
/// [`DeviceScopes::pop`].
pub struct DeviceScopes {
    out_of_memory: wgpu::ErrorScopeGuard,
    validation: wgpu::ErrorScopeGuard,
}

impl DeviceScopes {
    pub fn push(device: &wgpu::Device) -> Self {
        let out_of_memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        DeviceScopes {
            out_of_memory,
            validation,
        }
    }

    /// The first error the device reported since the push: out of memory first, since a
    /// failed allocation leaves an invalid resource whose later use is a validation error.
    pub fn pop(self) -> Option<wgpu::Error> {
        let validation = pollster::block_on(self.validation.pop());
        let out_of_memory = pollster::block_on(self.out_of_memory.pop());
        out_of_memory.or(validation)
    }
}

/// Runs `work` inside [`DeviceScopes`] on `device`: its value, and the first error the device
/// reported for it.
pub fn scoped<T>(device: &wgpu::Device, work: impl FnOnce() -> T) -> (T, Option<wgpu::Error>) {
    let scopes = DeviceScopes::push(device);
    let value = work();
    (value, scopes.pop())
}
