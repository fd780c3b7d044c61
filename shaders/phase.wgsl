// The phase functions, each normalised over the sphere: shared by the frame's passes
// (after common.wgsl) and the atmosphere's tables. CPU reference: src/atmosphere/phase.rs.

const PI: f32 = 3.14159265358979;

fn rayleigh_phase(c: f32) -> f32 {
    return 3.0 / (16.0 * PI) * (1.0 + c * c);
}

// Normalised Henyey–Greenstein, (1 − g²) in the numerator (the paper's eq (5) prints (1 − g)²).
fn hg_phase(c: f32, g: f32) -> f32 {
    let d = max(1.0 + g * g - 2.0 * g * c, 1e-6);
    return (1.0 - g * g) / (4.0 * PI * d * sqrt(d));
}
