// Slice endpoints (one texel per slice) and each slice's line through the shadow map.
//
// Slice i exits the screen at perimeter position u = i / N, walked counter-clockwise:
// left edge top to bottom, bottom edge left to right, right edge bottom to top, top edge
// right to left, along the outermost pixel centres. It enters at the epipole when the sun
// is on screen, else where the line from the epipole first meets the screen. A slice that
// would reach its exit from outside the screen (the sun beyond that edge) is invalid.
// Slices shorter than one pixel per sample are pushed out along their line; samples past
// the screen edge are then invalid.
//
// The slice's camera rays lie in one plane with the sun direction, which the orthographic
// sun projects onto one line of the shadow map: origin O (the camera, slid onto the map
// when off it) and direction D of one texel's length, toward the slice's far end.

@group(1) @binding(0) var<storage, read> params: EpipolarParams;

struct Ends {
    // entry.xy, exit.xy in NDC; x < -1e29 marks an invalid slice.
    @location(0) ends: vec4<u32>,
    // O.xy (uv), D.xy (uv per index step).
    @location(1) slice_uv: vec4<u32>,
};

// The screen boundary point at perimeter position u in [0, 1).
fn exit_point(u: f32, e: vec2<f32>) -> vec2<f32> {
    let edge = min(u32(floor(u * 4.0)), 3u);
    let f = fract(u * 4.0);
    switch edge {
        case 0u: { return vec2<f32>(-e.x, mix(e.y, -e.y, f)); }
        case 1u: { return vec2<f32>(mix(-e.x, e.x, f), -e.y); }
        case 2u: { return vec2<f32>(e.x, mix(-e.y, e.y, f)); }
        default: { return vec2<f32>(mix(e.x, -e.x, f), e.y); }
    }
}

fn invalid() -> Ends {
    let bad = vec4<f32>(-1e30);
    return Ends(pack4(bad), pack4(vec4<f32>(0.0)));
}

@fragment
fn fs_main(in: FullscreenOut) -> Ends {
    let i = u32(in.clip.x);
    let n = params.counts.x;
    let m = params.counts.y;
    let e = screen_extent(params);
    let epipole = params.epipole.xy;
    let u = f32(i) / f32(n);
    let exit = exit_point(u, e);
    var entry = epipole;
    if (!inside_screen(epipole, e)) {
        let d = exit - epipole;
        let t = clip_segment(epipole, d, e);
        // The line must enter before it leaves at the exit (t1 = 1), with some length.
        if (t.x > t.y || t.x > 1.0 - 1e-4) {
            return invalid();
        }
        entry = epipole + d * t.x;
    }
    var far_end = exit;
    let length_px = length((exit - entry) * 0.5 * params.screen.xy);
    if (length_px < 1e-3) {
        return invalid();
    }
    if (length_px < f32(m)) {
        far_end = entry + (exit - entry) * (f32(m) / length_px);
    }
    // The slice's shadow-map line: from the camera toward the far end's world point.
    let origin = eye_in_map();
    let ray = view_ray(ndc_to_uv(exit));
    let far_point = frame.camera_pos.xyz + normalize(ray) * params.values.y;
    let line = map_line(origin, shadow_space(far_point).xy - origin, 1.0 / f32(params.march.x));
    return Ends(pack4(vec4<f32>(entry, far_end)), pack4(line));
}
