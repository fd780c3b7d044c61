//! The one place where the adapter is chosen and its capabilities checked.

/// Failures that stop Komorebi before it draws anything; each says what to do.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no usable GPU adapter found ({details}).\n\
         Komorebi needs a Vulkan, Metal, DX12 or OpenGL driver. On headless Linux install \
         Mesa's software Vulkan driver (lavapipe):\n    sudo apt-get install mesa-vulkan-drivers\n\
         If WGPU_BACKEND is set, check that it names a backend this machine has \
         (e.g. WGPU_BACKEND=vulkan or WGPU_BACKEND=gl)."
    )]
    NoAdapter { details: String },
    #[error("the GPU adapter `{adapter}` refused to open a device: {source}")]
    RequestDevice { adapter: String, source: wgpu::RequestDeviceError },
    #[error("{what} = {value} exceeds this device's limit of {limit} (adapter `{adapter}`); choose a value of at most {limit}")]
    TooLarge { what: String, value: u32, limit: u32, adapter: String },
}

/// What the rest of the code may rely on, decided once at start-up.
#[derive(Clone, Debug)]
pub struct Capabilities {
    /// Timestamp queries inside and around passes: GPU time per pass.
    pub timestamps: bool,
    pub max_texture_2d: u32,
    pub adapter: wgpu::AdapterInfo,
}

pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub caps: Capabilities,
}

impl GpuContext {
    /// A device with no surface, for rendering to files and for tests.
    pub fn headless() -> Result<Self, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        pollster::block_on(Self::with_instance(instance, None))
    }

    pub async fn with_instance(
        instance: wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self, GpuError> {
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: surface,
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| GpuError::NoAdapter { details: e.to_string() })?;
        let info = adapter.get_info();
        let wanted = wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS;
        let features = adapter.features() & wanted;
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("komorebi"),
                required_features: features,
                required_limits: wgpu::Limits {
                    max_texture_dimension_2d: limits.max_texture_dimension_2d,
                    ..wgpu::Limits::downlevel_defaults()
                },
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|source| GpuError::RequestDevice { adapter: info.name.clone(), source })?;
        log::info!("adapter: {} ({:?}, {:?})", info.name, info.backend, info.device_type);
        let caps = Capabilities {
            timestamps: features.contains(wanted),
            max_texture_2d: device.limits().max_texture_dimension_2d,
            adapter: info,
        };
        Ok(GpuContext { instance, adapter, device, queue, caps })
    }

    /// Rejects a texture size the device cannot allocate, naming what asked for it.
    pub fn check_texture_size(&self, what: &str, value: u32) -> Result<(), GpuError> {
        if value > self.caps.max_texture_2d {
            return Err(GpuError::TooLarge {
                what: what.into(),
                value,
                limit: self.caps.max_texture_2d,
                adapter: self.caps.adapter.name.clone(),
            });
        }
        Ok(())
    }
}
