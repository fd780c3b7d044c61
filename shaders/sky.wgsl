// The sky and the sun disk, drawn at the far plane after the geometry so only
// uncovered pixels pay for it.


fn sky_radiance(dir: vec3<f32>) -> vec3<f32> {
    var sky = sky_base(dir);
    if (dot(dir, frame.sun_dir.xyz) > frame.sun_dir.w && dir.y > -0.01) {
        // The sunlight is spread over the part of the disk the moon leaves visible:
        // the crescent keeps the full disk's radiance.
        let visible = frame.sun_disk.y;
        let solid_angle = 2.0 * PI * (1.0 - frame.sun_dir.w) * max(visible, 1e-6);
        let clear = select(0.0, 1.0, !moon_hides(disk_coordinates(dir, frame.sun_disk.x)) && visible > 0.0);
        // The disk's true radiance (~1e6 kcd/m²) would overflow the f16 target.
        sky += min(frame.sun_color.rgb / solid_angle, vec3<f32>(30000.0)) * clear;
    }
    return sky;
}

struct SkyOut {
    @location(0) color: vec4<f32>,
    // Sky pixels sit at the far plane.
    @location(1) linear_depth: u32,
};

@fragment
fn fs_main(in: FullscreenOut) -> SkyOut {
    let far = frame.camera_fwd.w;
    if (u32(frame_branch.shading.w) != 0u) {
        return SkyOut(vec4<f32>(1.0), bitcast<u32>(far));
    }
    let dir = normalize(view_ray(in.uv));
    return SkyOut(vec4<f32>(sky_radiance(dir), 1.0), bitcast<u32>(far));
}
