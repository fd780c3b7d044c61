//! GPU plumbing: device creation and capability checks, readback, timestamp profiling.

pub mod context;
pub mod memory;
pub mod profiler;
pub mod readback;

pub use context::{GpuContext, GpuError};
pub use profiler::GpuProfiler;
