//! The one place where the adapter is chosen and its capabilities checked.

use std::sync::{Arc, Mutex};

/// Failures that stop Komorebi before it draws anything; each says what to do.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// A scene file that cannot be loaded (see [`crate::scene::gltf_file`]).
    #[error(transparent)]
    SceneFile(#[from] crate::scene::gltf_file::SceneFileError),
    #[error(
        "no usable GPU adapter found ({details}).\n\
         Komorebi needs a Vulkan, Metal, DX12 or OpenGL driver. On headless Linux install \
         Mesa's software Vulkan driver (lavapipe):\n    sudo apt-get install mesa-vulkan-drivers\n\
         If WGPU_BACKEND is set, check that it names a backend this machine has \
         (e.g. WGPU_BACKEND=vulkan or WGPU_BACKEND=gl)."
    )]
    /// No adapter was found: no driver, or `WGPU_BACKEND` names a backend this machine lacks.
    NoAdapter {
        /// wgpu's reason.
        details: String,
    },
    #[error("the GPU adapter `{adapter}` refused to open a device: {source}")]
    /// The adapter refused to open a device with the features and limits asked for.
    RequestDevice {
        /// The adapter's name.
        adapter: String,
        /// wgpu's error.
        source: wgpu::RequestDeviceError,
    },
    #[error("{what} = {value} exceeds this device's limit of {limit} (adapter `{adapter}`); choose a value of at most {limit}")]
    /// A requested texture size exceeds the device's limit (see [`GpuContext::check_texture_size`]).
    TooLarge {
        /// What asked for the size: an option or setting such as `--width` or `shadow.resolution`.
        what: String,
        /// The size asked for, texels.
        value: u32,
        /// The device's largest 2D texture dimension, texels.
        limit: u32,
        /// The adapter's name.
        adapter: String,
    },
    #[error("cannot create the {what} on the {backend}: {message}\n{hint}")]
    /// Something could not be created on this backend (see [`GpuContext::creating`] and [`creating`]).
    Creation {
        /// What was being created.
        what: String,
        /// The backend in words, usually with the adapter: "Vulkan backend (adapter `…`)".
        backend: String,
        /// The errors the error scopes caught, joined by "; ".
        message: String,
        /// What to try: smaller sizes when the device ran out of memory, another backend otherwise.
        hint: &'static str,
    },
    #[error("the GPU reported an error during {what}: {message}")]
    /// The device reported errors during an operation: errors no scope caught (see
    /// [`GpuContext::check`]), a failed poll or a failed readback.
    Device {
        /// The operation, e.g. "a frame" or "a readback".
        what: String,
        /// The errors, joined by "; ".
        message: String,
    },
    #[error(
        "the GPU device on `{adapter}` was lost ({reason}); nothing more can be drawn on it.\n\
         Restart Komorebi. If it happens again, update the graphics driver, choose smaller \
         --width/--height or shadow.resolution, or try another backend (WGPU_BACKEND=vulkan or WGPU_BACKEND=gl)."
    )]
    /// The device went away: a driver reset, a removed GPU, or `device.destroy()`
    /// (see [`GpuContext::lose_device`]). Every later frame fails with this error at once.
    DeviceLost {
        /// The adapter's name.
        adapter: String,
        /// wgpu's reason and message.
        reason: String,
    },
}

/// What the rest of the code may rely on, decided once at start-up.
#[derive(Clone, Debug)]
pub struct Capabilities {
    /// Timestamp queries inside and around passes: GPU time per pass.
    pub timestamps: bool,
    /// Largest width or height of a 2D texture the device allows, texels.
    pub max_texture_2d: u32,
    /// Whether a surface may be viewed in other formats than its own (GL cannot): the
    /// viewer draws its UI through a non-sRGB view of the sRGB surface where it may.
    pub surface_view_formats: bool,
    /// The adapter's name, backend and device type, for logs and reports.
    pub adapter: wgpu::AdapterInfo,
}

/// The wgpu instance, adapter, device and queue Komorebi renders with, and what they can do.
pub struct GpuContext {
    /// The instance the adapter was requested from.
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The device; errors no scope catches are collected for [`GpuContext::check`].
    pub device: wgpu::Device,
    /// The device's queue.
    pub queue: wgpu::Queue,
    /// What the device can do, decided once at start-up.
    pub caps: Capabilities,
    /// wgpu errors no error scope caught, in order. wgpu's default handler panics on
    /// them; Komorebi collects them instead and turns them into [`GpuError::Device`]
    /// at the next [`GpuContext::check`].
    uncaptured: Arc<Mutex<Vec<String>>>,
    /// Why the device was lost, once it has been: set by wgpu's device-lost callback.
    lost: Arc<Mutex<Option<String>>>,
    /// The test hook `KOMOREBI_LOSE_DEVICE_AFTER_FRAMES=N`: the device is destroyed as
    /// frame N+1 begins, so tests can check that every front end reports a lost device.
    lose_after_frames: Option<u64>,
    /// Frames begun on this device ([`GpuContext::begin_frame`]).
    frames_begun: std::sync::atomic::AtomicU64,
}

/// The environment variable of the device-loss test hook (see [`GpuContext::begin_frame`]).
pub const LOSE_DEVICE_AFTER_FRAMES: &str = "KOMOREBI_LOSE_DEVICE_AFTER_FRAMES";

impl GpuContext {
    /// A device with no surface, for rendering to files and for tests. `WGPU_BACKEND`
    /// picks the backend, as everywhere in wgpu.
    pub fn headless() -> Result<Self, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        pollster::block_on(Self::with_instance(instance, None))
    }

    /// A headless device on the given backends only, whatever `WGPU_BACKEND` says: how
    /// tests compare the GL and Vulkan backends in one process.
    pub fn headless_on(backends: wgpu::Backends) -> Result<Self, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = backends;
        pollster::block_on(Self::with_instance(wgpu::Instance::new(desc), None))
    }

    /// Opens a high-performance adapter from `instance` (one that can present to `surface`,
    /// if given) and a device on it, with timestamp queries where the adapter has them.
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
        // Subgroup operations let a 2×2 quad share the sun disk's blocker search
        // (`shadow.shared_search`); without them each pixel searches alone.
        let features = adapter.features() & (wanted | wgpu::Features::SUBGROUP);
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("komorebi"),
                required_features: features,
                required_limits: wgpu::Limits {
                    max_texture_dimension_2d: limits.max_texture_dimension_2d,
                    // Readbacks go in bands of this size; larger bands mean fewer round trips.
                    max_buffer_size: limits.max_buffer_size,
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
            surface_view_formats: adapter
                .get_downlevel_capabilities()
                .flags
                .contains(wgpu::DownlevelFlags::SURFACE_VIEW_FORMATS),
            adapter: info,
        };
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let message = describe(&e);
            log::error!("wgpu: {message}");
            if let Ok(mut v) = sink.lock() {
                v.push(message);
            }
        }));
        let lost = Arc::new(Mutex::new(None));
        let lost_sink = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            log::error!("wgpu: device lost ({reason:?}): {message}");
            if let Ok(mut l) = lost_sink.lock() {
                *l = Some(format!("{reason:?}: {message}"));
            }
        });
        let lose_after_frames = std::env::var(LOSE_DEVICE_AFTER_FRAMES).ok().and_then(|v| v.parse().ok());
        let frames_begun = Default::default();
        Ok(GpuContext { instance, adapter, device, queue, caps, uncaptured, lost, lose_after_frames, frames_begun })
    }

    /// For tests and soaks: any wgpu error no error scope catches panics at the call that
    /// caused it, as wgpu's own default handler does, so the test that caused it fails
    /// there rather than at some later frame. Applications keep the collecting handler.
    pub fn panic_on_uncaptured_errors(&self) {
        self.device
            .on_uncaptured_error(Arc::new(|e: wgpu::Error| panic!("wgpu error no scope caught: {}", describe(&e))));
    }

    /// Called by the renderer as each frame begins: fails at once with
    /// [`GpuError::DeviceLost`] once the device is gone, so no front end records, waits
    /// on or reads back from a dead device. Carries the `KOMOREBI_LOSE_DEVICE_AFTER_FRAMES`
    /// test hook.
    pub fn begin_frame(&self) -> Result<(), GpuError> {
        use std::sync::atomic::Ordering;
        let begun = self.frames_begun.fetch_add(1, Ordering::Relaxed);
        if self.lose_after_frames == Some(begun) {
            log::warn!("{LOSE_DEVICE_AFTER_FRAMES}={begun}: destroying the device");
            self.lose_device();
        }
        self.check_lost()
    }

    /// Destroys the device, as a driver reset would: the test hook behind device-loss
    /// tests. Everything after it fails with [`GpuError::DeviceLost`].
    pub fn lose_device(&self) {
        self.device.destroy();
        // wgpu calls the lost callback on destroy; say so here too in case a backend defers it.
        if let Ok(mut l) = self.lost.lock() {
            l.get_or_insert_with(|| "Destroyed: the device was destroyed".into());
        }
    }

    /// [`GpuError::DeviceLost`] if the device has been lost.
    pub fn check_lost(&self) -> Result<(), GpuError> {
        match self.lost.lock().ok().and_then(|l| l.clone()) {
            Some(reason) => Err(GpuError::DeviceLost { adapter: self.caps.adapter.name.clone(), reason }),
            None => Ok(()),
        }
    }

    /// Runs `create` (pipelines, textures, a whole pass) inside error scopes, so that
    /// a pipeline a backend cannot build or a texture it cannot allocate becomes a
    /// [`GpuError::Creation`] that names `what` and the backend, never a panic.
    pub fn creating<T>(&self, what: &str, create: impl FnOnce() -> T) -> Result<T, GpuError> {
        let backend = format!("{:?} backend (adapter `{}`)", self.caps.adapter.backend, self.caps.adapter.name);
        creating(&self.device, what, &backend, create)
    }

    /// Errors the device reported since the last check, as one [`GpuError::Device`].
    /// A lost device comes first: once it is gone, what else went wrong is noise.
    pub fn check(&self, what: &str) -> Result<(), GpuError> {
        self.check_lost()?;
        let errors = self.uncaptured.lock().map(|mut v| std::mem::take(&mut *v)).unwrap_or_default();
        if errors.is_empty() {
            return Ok(());
        }
        let what = format!("{what} on `{}`", self.caps.adapter.name);
        Err(GpuError::Device { what, message: errors.join("; ") })
    }

    /// The backend in words, for reports.
    pub fn backend_name(&self) -> String {
        format!("{:?}", self.caps.adapter.backend)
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

/// [`GpuContext::creating`] for any device (the library's caller's): runs `create` inside
/// error scopes and turns what they catch into a [`GpuError::Creation`] naming `what`
/// and `backend` (words such as "Vulkan backend (adapter …)").
pub fn creating<T>(
    device: &wgpu::Device,
    what: &str,
    backend: &str,
    create: impl FnOnce() -> T,
) -> Result<T, GpuError> {
    let scopes = [wgpu::ErrorFilter::Validation, wgpu::ErrorFilter::OutOfMemory, wgpu::ErrorFilter::Internal]
        .map(|f| device.push_error_scope(f));
    let value = create();
    let errors: Vec<wgpu::Error> =
        scopes.into_iter().rev().filter_map(|scope| pollster::block_on(scope.pop())).collect();
    if errors.is_empty() {
        return Ok(value);
    }
    let out_of_memory = errors.iter().any(|e| matches!(e, wgpu::Error::OutOfMemory { .. }));
    Err(GpuError::Creation {
        what: what.into(),
        backend: backend.into(),
        message: errors.iter().map(describe).collect::<Vec<_>>().join("; "),
        hint: if out_of_memory {
            "The device ran out of memory: choose a smaller --width/--height or shadow.resolution."
        } else {
            "Another backend may work: WGPU_BACKEND=vulkan or WGPU_BACKEND=gl."
        },
    })
}

/// One line per wgpu error: its description, then each source not already said.
fn describe(e: &wgpu::Error) -> String {
    let mut text = e.to_string().trim().to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        let line = s.to_string();
        if !text.contains(line.trim()) {
            text = format!("{text}: {}", line.trim());
        }
        source = s.source();
    }
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}
