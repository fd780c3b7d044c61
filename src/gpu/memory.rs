//! How much memory the process and the device hold: resident set size from the kernel,
//! and wgpu's live-object counters. Leak tests and the viewer's soak read these.

/// wgpu's counts of live objects and bytes (its `counters` feature), for leak checks.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct GpuCounts {
    /// Live buffers.
    pub buffers: isize,
    /// Live textures.
    pub textures: isize,
    /// Live texture views.
    pub texture_views: isize,
    /// Live bind groups.
    pub bind_groups: isize,
    /// Live render and compute pipelines.
    pub pipelines: isize,
    /// Live samplers.
    pub samplers: isize,
    /// Live shader modules.
    pub shader_modules: isize,
    /// Live query sets.
    pub query_sets: isize,
    /// Bytes of memory held by live buffers.
    pub buffer_bytes: isize,
    /// Bytes of memory held by live textures.
    pub texture_bytes: isize,
    /// Live device memory allocations.
    pub allocations: isize,
}

impl GpuCounts {
    /// The device's counts now.
    pub fn of(device: &wgpu::Device) -> Self {
        let h = device.get_internal_counters().hal;
        GpuCounts {
            buffers: h.buffers.read(),
            textures: h.textures.read(),
            texture_views: h.texture_views.read(),
            bind_groups: h.bind_groups.read(),
            pipelines: h.render_pipelines.read() + h.compute_pipelines.read(),
            samplers: h.samplers.read(),
            shader_modules: h.shader_modules.read(),
            query_sets: h.query_sets.read(),
            buffer_bytes: h.buffer_memory.read(),
            texture_bytes: h.texture_memory.read(),
            allocations: h.memory_allocations.read(),
        }
    }
}

/// The process's resident set size in bytes (Linux; `None` elsewhere).
pub fn resident_bytes() -> Option<u64> {
    status_kib("VmRSS:").map(|k| k * 1024)
}

/// The process's peak resident set size in bytes (Linux; `None` elsewhere).
pub fn peak_resident_bytes() -> Option<u64> {
    status_kib("VmHWM:").map(|k| k * 1024)
}

fn status_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line[field.len()..].trim().trim_end_matches("kB").trim().parse().ok()
}

#[cfg(test)]
mod tests {
    #[cfg(target_os = "linux")]
    #[test]
    fn resident_size_is_read_and_grows_with_a_touched_allocation() {
        let before = super::resident_bytes().expect("VmRSS");
        let block = vec![1u8; 64 << 20];
        let after = super::resident_bytes().expect("VmRSS");
        assert!(block.iter().step_by(4096).all(|b| *b == 1));
        assert!(after >= before + (48 << 20), "{before} -> {after}");
        assert!(super::peak_resident_bytes().unwrap() >= after);
    }
}
