//! Light-shaft techniques. Each reads the shaded frame's buffers and adds into `hdr`
//! before the tonemap. Every algorithm also exists once in plain f64 CPU code
//! ([`reference`]) that the GPU output is tested against.

pub mod radial;
pub mod reference;
