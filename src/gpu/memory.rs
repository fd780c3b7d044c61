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

/// What the C heap (glibc's malloc: Rust's allocator here, and Mesa's drivers') holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct HeapStats {
    /// Bytes in live allocations, small and mmap'd.
    pub in_use: u64,
    /// Bytes the allocator holds free for reuse: its high-water mark beyond `in_use`.
    pub free: u64,
}

/// The system allocator, counting the bytes it holds for Rust code (Komorebi, wgpu,
/// egui and the other crates): the binary installs it as its `#[global_allocator]`, so
/// the soak can tell a leak of Rust allocations from the C heap the drivers use.
pub struct CountingAllocator;

static RUST_HEAP_BYTES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

// SAFETY: every call goes to `System` unchanged; the counter only adds what it handed out
// and subtracts what it took back, by the layouts the caller gives.
unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let p = unsafe { std::alloc::System.alloc(layout) };
        if !p.is_null() {
            RUST_HEAP_BYTES.fetch_add(layout.size(), std::sync::atomic::Ordering::Relaxed);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let p = unsafe { std::alloc::System.alloc_zeroed(layout) };
        if !p.is_null() {
            RUST_HEAP_BYTES.fetch_add(layout.size(), std::sync::atomic::Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { std::alloc::System.dealloc(ptr, layout) };
        RUST_HEAP_BYTES.fetch_sub(layout.size(), std::sync::atomic::Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let p = unsafe { std::alloc::System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            RUST_HEAP_BYTES.fetch_add(new_size, std::sync::atomic::Ordering::Relaxed);
            RUST_HEAP_BYTES.fetch_sub(layout.size(), std::sync::atomic::Ordering::Relaxed);
        }
        p
    }
}

/// Bytes Rust code holds from the heap, where the binary counts them
/// ([`CountingAllocator`]); `None` in a process that does not (tests, a host app).
pub fn rust_heap_bytes() -> Option<u64> {
    let n = RUST_HEAP_BYTES.load(std::sync::atomic::Ordering::Relaxed);
    (n > 0).then_some(n as u64)
}

/// The heap's statistics (glibc's `mallinfo2`; `None` on other platforms).
pub fn heap_stats() -> Option<HeapStats> {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallinfo2 only reads the allocator's counters.
        let m = unsafe { libc::mallinfo2() };
        Some(HeapStats { in_use: (m.uordblks + m.hblkhd) as u64, free: m.fordblks as u64 })
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    None
}

/// Returns the heap's free pages to the system (glibc's `malloc_trim`), so that the
/// resident size reads what is in use rather than the allocator's high-water mark; a
/// no-op elsewhere.
pub fn trim_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim takes the allocator's own lock; no pointer is involved.
    unsafe {
        libc::malloc_trim(0);
    }
}

fn status_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line[field.len()..].trim().trim_end_matches("kB").trim().parse().ok()
}

#[cfg(test)]
mod tests {
    /// One test, not two: the heap's counters are the process's. Other tests of this
    /// binary run meanwhile and allocate and free a few MB (once 0.5 MB freed while the
    /// block went in made the heap grow by less than the block, and once 7.9 MB made it
    /// grow by 88.1 MB): each bound leaves 16 MB for them, against a 96 MB block, which
    /// still tells a counter that does not follow the block from one that does.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[test]
    fn resident_size_and_heap_follow_a_touched_block_and_trimming_returns_it() {
        let (rss_before, heap_before) = (super::resident_bytes().expect("VmRSS"), super::heap_stats().unwrap());
        let block = vec![7u8; 96 << 20];
        let (rss_during, heap_during) = (super::resident_bytes().unwrap(), super::heap_stats().unwrap());
        assert!(block.iter().step_by(4096).all(|b| *b == 7));
        assert!(rss_during >= rss_before + (80 << 20), "{rss_before} -> {rss_during}");
        assert!(super::peak_resident_bytes().unwrap() >= rss_during);
        assert!(heap_during.in_use >= heap_before.in_use + (80 << 20), "{heap_before:?} -> {heap_during:?}");
        drop(block);
        super::trim_heap();
        let heap_after = super::heap_stats().unwrap();
        assert!(heap_after.in_use < heap_during.in_use - (80 << 20), "{heap_during:?} -> {heap_after:?}");
        assert!(super::resident_bytes().unwrap() < rss_during - (80 << 20), "a trimmed heap gives its pages back");
    }
}
