//! Per-frame inputs derived on the CPU: cameras, the sun, the sun's shadow cascades fitted
//! to the view ([`cascades`]), the medium's coefficients, and the uniform block every shader reads. Everything above
//! the scene uses these types: passes, techniques, the frame and the front ends.

use crate::atmosphere::physical::PhysicalSky;
use crate::atmosphere::preetham::PreethamSky;
use crate::atmosphere::{sunlight, Coefficients};
use crate::scene::sun::Eclipse;
use crate::scene::{Aabb, Camera, Sun};
use crate::settings::{DebugView, Settings, ShadowSoftness};
use glam::{DVec3, Mat4, Vec2, Vec3, Vec4};

pub mod cascades;
pub use cascades::{CascadeUniform, ShadowCascades, MAX_CASCADES};

/// Mirrors `struct Frame` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniforms {
    /// World to clip of the camera (reversed Z for Komorebi's own).
    pub view_proj: [[f32; 4]; 4],
    /// Clip to world, for rebuilding view rays (paper eq (2)).
    pub inv_view_proj: [[f32; 4]; 4],
    /// World to the sun's shadow-map clip space (orthographic): the nearest cascade's,
    /// which `cascades` are relative to.
    pub light_view_proj: [[f32; 4]; 4],
    /// xyz: eye position (m); w: near plane (m).
    pub camera_pos: [f32; 4],
    /// xyz: unit view direction; w: far plane (m).
    pub camera_fwd: [f32; 4],
    /// xyz: unit vector toward the sun; w: cos of the sun's angular radius.
    pub sun_dir: [f32; 4],
    /// rgb: sunlight reaching the scene (HDR units × π); w: fraction of the disk above the horizon.
    pub sun_color: [f32; 4],
    /// rgb: sky radiance at the zenith (ambient light).
    pub sky_zenith: [f32; 4],
    /// rgb: sky radiance averaged around the horizon (ambient light).
    pub sky_horizon: [f32; 4],
    /// Shadow texel size (m), normal offset (texels), constant bias (shadow depth), PCF radius.
    pub shadow: [f32; 4],
    /// Ambient scale, Blinn-Phong shininess, exposure multiplier, debug view id.
    pub shading: [f32; 4],
    /// Target width and height in pixels, and their reciprocals.
    pub viewport: [f32; 4],
    /// x: seconds of animation; y: wind strength (0 = still).
    pub time: [f32; 4],
    /// Preetham's Perez coefficients A..E, each for (Y, x, y).
    pub sky_perez: [[f32; 4]; 5],
    /// Per channel zenith value / F(0, θs) for (Y, x, y); w: twilight scale.
    pub sky_norm: [f32; 4],
    /// Clear-air Rayleigh β (m⁻¹); w: distance where aerial perspective starts (m).
    pub aerial_rayleigh: [f32; 4],
    /// Clear-air Mie β (m⁻¹); w: Henyey–Greenstein g.
    pub aerial_mie: [f32; 4],
    /// x: tan of the sun's angular radius; y: fraction of the disk the moon leaves
    /// visible; zw: the moon's centre relative to the sun's, in sun radii, along the
    /// shadow map's x and y axes (far away when there is no eclipse).
    pub sun_disk: [f32; 4],
    /// xyz: the shadow map's x axis in world space; w: the map's width, metres.
    pub shadow_x: [f32; 4],
    /// xyz: the shadow map's y axis in world space; w: the map's height, metres.
    pub shadow_y: [f32; 4],
    /// x: 1 for `sun_disk` soft shadows, 0 for hard; y: filter taps; z: blocker-search
    /// taps; w: taps per march sample with `volumetric.soft_shadows` (0 = hard march).
    pub shadow_soft: [f32; 4],
    /// x: metres per unit of shadow-map depth, negative where depth grows toward the
    /// sun; y: the map depth of the casters' top (where a blocker search can stop
    /// looking); zw: unused.
    pub shadow_depth: [f32; 4],
    /// The haze as its own term ([`crate::atmosphere::HeightFog`]): x: density at and
    /// below the base (m⁻¹; 0 when the haze is plain homogeneous and so part of every
    /// technique's Mie coefficient); y: scale height H (m; 0: no falloff); z: base
    /// height (m); w: noise amplitude.
    pub haze: [f32; 4],
    /// The haze's noise: xyz: its drift so far (m); w: 1 / `atmosphere.noise_scale_m`.
    pub haze_noise: [f32; 4],
    /// x: how many of `volumes` are in use; yzw: unused.
    pub volume_count: [u32; 4],
    /// The local fog volumes (`atmosphere.volumes`), the first `volume_count.x` in use.
    pub volumes: [FogVolumeUniform; crate::settings::MAX_FOG_VOLUMES],
    /// x: how many of `lights` are in use; yzw: unused.
    pub light_count: [u32; 4],
    /// The local lights (`lights`), the first `light_count.x` in use.
    pub lights: [LocalLightUniform; crate::settings::MAX_LIGHTS],
    /// x: the sun's shadow cascades in use; yzw: unused.
    pub cascade_count: [f32; 4],
    /// The sun's cascades relative to cascade 0, whose matrix is `light_view_proj`.
    pub cascades: [CascadeUniform; MAX_CASCADES],
    /// The physical sky ([`crate::passes::atmosphere`]; zero with Preetham's): x: the
    /// eye's altitude and y: the ground's radius, km; z: the aerial-perspective volume's
    /// range, km; w: unused. Which sky a pass draws is its pipeline constant.
    pub sky_physical: [f32; 4],
}

/// One local light ([`crate::atmosphere::local_light::LocalLight`]); mirrors `struct
/// LocalLight` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LocalLightUniform {
    /// A shadowed spot's perspective shadow map's view-projection ([`spot_shadow_view_proj`]).
    pub view_proj: [[f32; 4]; 4],
    /// xyz: position (m); w: range (m).
    pub position: [f32; 4],
    /// xyz: unit axis; w: cos of the outer half-angle, −2 for a point light.
    pub axis: [f32; 4],
    /// rgb: intensity (kcd per channel); w: cos of the inner half-angle.
    pub intensity: [f32; 4],
    /// x: shadow-map layer, −1 for none; y: a texel's width per metre of distance from
    /// the light; z: the normal offset and w: the constant bias toward the light, both
    /// in texels.
    pub shadow: [f32; 4],
}

/// The near plane of a spot's shadow map, metres: casters nearer the light than this
/// cast nothing (a light inside a wall then shines from the wall's inside).
pub const SPOT_SHADOW_NEAR_M: f32 = 0.05;

/// A shadowed spot's perspective shadow map: from the light along its axis, a square
/// field of view of twice `outer_deg` (plus a texel's margin so the filter's taps stay
/// inside), reversed Z with an infinite far plane (depth = near / distance along the
/// axis), so that f32 depth keeps its precision far from the light.
pub fn spot_shadow_view_proj(light: &crate::settings::LightSettings, resolution: u32) -> Mat4 {
    let position = Vec3::from(light.position);
    let axis = Vec3::from(light.direction).normalize_or(Vec3::NEG_Y);
    let up = if axis.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let view = glam::camera::rh::view::look_to_mat4(position, axis, up);
    let margin = 1.0 + 4.0 / resolution.max(1) as f32;
    let half = (light.outer_deg.to_radians().tan() * margin).atan();
    glam::camera::rh::proj::directx::perspective_infinite_reverse(2.0 * half, 1.0, SPOT_SHADOW_NEAR_M) * view
}

/// A texel's width per metre of distance along a spot's axis in its shadow map.
pub fn spot_shadow_texel_per_m(light: &crate::settings::LightSettings, resolution: u32) -> f32 {
    let margin = 1.0 + 4.0 / resolution.max(1) as f32;
    2.0 * light.outer_deg.to_radians().tan() * margin / resolution.max(1) as f32
}

/// The view-projections of the shadowed lights, in layer order (the order of
/// `settings.lights`), as the light shadow pass draws them.
pub fn spot_shadow_layers(settings: &Settings) -> impl Iterator<Item = Mat4> + '_ {
    let res = settings.shadow.light_resolution;
    settings.lights.iter().filter(|l| casts_shadow(l)).map(move |l| spot_shadow_view_proj(l, res))
}

/// What a shadow map's swaying leaves depend on: (animation time, wind strength) while
/// the wind blows; None while the leaves are still. Two frames with the same value draw
/// the leaves in the same place.
pub fn swaying_leaves(time_s: f32, wind: f32) -> Option<[f32; 2]> {
    (wind != 0.0).then_some([time_s, wind])
}

/// Whether a light has a shadow map: a spot with `shadows = true` (settings refuse it on points).
pub fn casts_shadow(light: &crate::settings::LightSettings) -> bool {
    light.shadows && light.kind == crate::settings::LightKind::Spot
}

impl LocalLightUniform {
    fn new(l: &crate::atmosphere::local_light::LocalLight) -> Self {
        let spot = l.kind == crate::settings::LightKind::Spot;
        let f = |v: f64| v as f32;
        LocalLightUniform {
            view_proj: Mat4::IDENTITY.to_cols_array_2d(),
            position: l.position.as_vec3().extend(f(l.range)).to_array(),
            axis: l.axis.as_vec3().extend(if spot { f(l.cos_outer) } else { -2.0 }).to_array(),
            intensity: l.intensity.as_vec3().extend(f(l.cos_inner)).to_array(),
            shadow: [-1.0, 0.0, 0.0, 0.0],
        }
    }
}

/// The lights' uniforms and their count; shadowed spots take map layers 0, 1, … in order.
fn light_uniforms(settings: &Settings) -> ([u32; 4], [LocalLightUniform; crate::settings::MAX_LIGHTS]) {
    let mut out = [LocalLightUniform::default(); crate::settings::MAX_LIGHTS];
    let sh = &settings.shadow;
    let mut layer = 0.0;
    for (slot, l) in out.iter_mut().zip(&settings.lights) {
        *slot = LocalLightUniform::new(&crate::atmosphere::local_light::LocalLight::from_settings(l));
        if casts_shadow(l) {
            slot.view_proj = spot_shadow_view_proj(l, sh.light_resolution).to_cols_array_2d();
            let texel = spot_shadow_texel_per_m(l, sh.light_resolution);
            slot.shadow = [layer, texel, sh.normal_offset, sh.constant_bias];
            layer += 1.0;
        }
    }
    ([settings.lights.len().min(out.len()) as u32, 0, 0, 0], out)
}

/// One fog volume ([`crate::atmosphere::volumes::LocalVolume`]) with the constants its
/// shader formulas need for this frame's sun; mirrors `struct FogVolume` in
/// shaders/common.wgsl, which says what each field holds for each shape.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FogVolumeUniform {
    /// xyz: centre (m); w: 0 for a box, 1 for an ellipsoid.
    pub centre: [f32; 4],
    /// Box: half extents (m); ellipsoid: 1 / radii. w: density (m⁻¹).
    pub scale: [f32; 4],
    /// Box: 1 / the sun direction per axis; ellipsoid: the sun direction / radii, w: its
    /// squared length.
    pub sun: [f32; 4],
    /// Box: the half-density surface's half extents; ellipsoid: x: k² (that surface is
    /// the ellipsoid scaled by k), y: the smallest radius. w: the soft edge's width (m).
    pub core: [f32; 4],
    /// x: the radius of a sphere about the centre holding the volume (m), for culling.
    pub bound: [f32; 4],
}

impl FogVolumeUniform {
    fn new(v: &crate::atmosphere::volumes::LocalVolume, to_sun: Vec3) -> Self {
        let (half, core) = (v.half.as_vec3(), v.half_density_extents().as_vec3());
        let density = v.density as f32;
        let (scale, sun, core) = match v.shape {
            crate::settings::VolumeShape::Box => {
                let tiny = |c: f32| if c.abs() < 1e-20 { 1e-20 } else { c };
                let inv = Vec3::ONE / Vec3::new(tiny(to_sun.x), tiny(to_sun.y), tiny(to_sun.z));
                (half, inv.extend(0.0), core)
            }
            crate::settings::VolumeShape::Ellipsoid => {
                let k = core.x / half.x;
                let along = to_sun / half;
                (Vec3::ONE / half, along.extend(along.length_squared()), Vec3::new(k * k, half.min_element(), 0.0))
            }
        };
        let shape = (v.shape == crate::settings::VolumeShape::Ellipsoid) as u32 as f32;
        FogVolumeUniform {
            centre: v.centre.as_vec3().extend(shape).to_array(),
            scale: scale.extend(density).to_array(),
            sun: sun.to_array(),
            core: core.extend(v.edge as f32).to_array(),
            bound: [v.bounding_radius() as f32 * 1.001, 0.0, 0.0, 0.0],
        }
    }
}

/// The volumes' uniforms and their count.
fn volume_uniforms(
    settings: &Settings,
    to_sun: Vec3,
) -> ([u32; 4], [FogVolumeUniform; crate::settings::MAX_FOG_VOLUMES]) {
    let mut out = [FogVolumeUniform::default(); crate::settings::MAX_FOG_VOLUMES];
    let volumes = &settings.atmosphere.volumes;
    for (slot, v) in out.iter_mut().zip(volumes) {
        *slot = FogVolumeUniform::new(&crate::atmosphere::volumes::LocalVolume::from_settings(v), to_sun);
    }
    ([volumes.len().min(out.len()) as u32, 0, 0, 0], out)
}

/// The orthographic sun camera covering what the main camera sees.
#[derive(Clone, Copy, Debug)]
pub struct ShadowFrustum {
    /// World to the map's clip space.
    pub view_proj: Mat4,
    /// World size of one shadow-map texel, metres.
    pub texel_size: f32,
    /// Depth range of the orthographic projection, metres.
    pub depth_range: f32,
    /// Map depth (0..1) of the casters' side nearest the sun: no blocker sits above it.
    pub caster_top: f32,
    /// 1 where map depth grows away from the sun (Komorebi's own map), −1 where it
    /// grows toward it (a reversed-Z map of the application's).
    pub depth_sign: f32,
}

impl ShadowFrustum {
    /// The same frustum for a reversed-Z map: depth 1 nearest the sun.
    pub fn reversed(self) -> Self {
        ShadowFrustum { caster_top: 1.0, depth_sign: -1.0, ..self }
    }

    /// The map's x (`i` = 0) or y (1) axis as a world-space unit vector, with the map's
    /// extent along it in metres as w: read off the orthographic matrix's rows.
    pub fn axis(&self, i: usize) -> Vec4 {
        let row = self.view_proj.row(i).truncate();
        let scale = row.length().max(1e-12);
        (row / scale).extend(2.0 / scale)
    }

    /// The frustum of a caller's own orthographic sun shadow map: texel size and depth
    /// range read off the matrix, for a map in standard depth with no known casters'
    /// top ([`ShadowFrustum::reversed`] turns it). `None` if the projection is not
    /// orthographic.
    pub fn from_light_matrix(view_proj: Mat4, resolution: u32) -> Option<Self> {
        let row = |i: usize| view_proj.row(i);
        let affine = row(3).truncate().length() < 1e-6 && (row(3).w - 1.0).abs() < 1e-6;
        let (x, y, z) = (row(0).truncate().length(), row(1).truncate().length(), row(2).truncate().length());
        if !(affine && x > 0.0 && y > 0.0 && z > 0.0 && view_proj.is_finite()) {
            return None;
        }
        // Clip x and y span 2 over the map's width and height; depth spans 1.
        let texel_size = (2.0 / x).max(2.0 / y) / resolution.max(1) as f32;
        Some(ShadowFrustum { view_proj, texel_size, depth_range: 1.0 / z, caster_top: 0.0, depth_sign: 1.0 })
    }
}

/// What a temporal technique may reuse from the frames before this one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameHistory {
    /// Frames since the history began: 0 on a frame with no history. Temporal
    /// techniques advance their jitter by it, so N frames take N distinct sample sets
    /// and the first frame samples exactly as a non-temporal one.
    pub index: u32,
    /// The previous frame's camera, for reprojecting its results; `None` when the
    /// history must be dropped: the first frame, a camera cut or teleport, a resize or
    /// a change of settings other than the camera.
    pub previous: Option<Camera>,
    /// Consecutive frames, this one included, in which nothing moved: the camera equals
    /// the previous frame's and the leaves are still (no wind). 0 when something moved.
    /// A still view converges like a progressive renderer: temporal techniques may
    /// weight their history by n/(n+1) instead of a fixed weight.
    pub still_frames: u32,
}

impl FrameHistory {
    /// No history: the first frame, or the first after a cut.
    pub const NONE: FrameHistory = FrameHistory { index: 0, previous: None, still_frames: 0 };

    /// The history of the frame after one seen through `camera` with this history.
    pub fn next(self, camera: Camera) -> FrameHistory {
        FrameHistory { index: self.index.saturating_add(1), previous: Some(camera), still_frames: self.still_frames }
    }

    /// This history with `still_frames` counted for a frame seen through `camera`, with
    /// leaves swaying (`animated`) or not.
    pub fn with_stillness(mut self, camera: &Camera, animated: bool) -> FrameHistory {
        let still = !animated && self.previous.is_some_and(|p| p == *camera);
        self.still_frames = if still { self.still_frames.saturating_add(1) } else { 0 };
        self
    }

    /// The weight of the history in a blend. A view still since its history began
    /// takes n/(n+1) at frame n, the running mean of every frame so far, so it converges
    /// instead of settling into an exponential average's endless 1 − `weight` jitter; a
    /// view that moved takes `weight`, rising toward n/(n+1) once it has been still for
    /// n frames. Capped at 1 − 1/1024. A `weight` of 0 turns the history off.
    pub fn blend_weight(&self, weight: f32) -> f32 {
        if weight <= 0.0 {
            return 0.0;
        }
        let n = self.still_frames as f32;
        let progressive = (n / (n + 1.0)).min(1.0 - 1.0 / 1024.0);
        if self.still_frames >= self.index {
            progressive
        } else {
            weight.max(progressive)
        }
    }

    /// Whether the camera moved from `previous` to `current` too far in one frame for
    /// reprojection to mean anything (a teleport): more than 5 m, or 30° of view direction.
    pub fn is_cut(previous: &Camera, current: &Camera) -> bool {
        let moved = previous.position.distance(current.position) > 5.0;
        let turned = previous.forward().dot(current.forward()) < 30f32.to_radians().cos();
        moved || turned || previous.aspect != current.aspect || previous.fov_y_rad != current.fov_y_rad
    }
}

/// Everything about a frame that is worth reporting (`frame.json`) or testing.
#[derive(Clone, Debug)]
pub struct FrameInfo {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// The camera the frame is seen through.
    pub camera: Camera,
    /// The sun's position and size.
    pub sun: Sun,
    /// Unit vector toward the sun.
    pub sun_direction: Vec3,
    /// The sun's screen position, 0..1 with y down; may lie outside 0..1.
    pub sun_uv: Vec2,
    /// Whether the sun is in front of the camera (`sun_uv` is meaningful).
    pub sun_in_front: bool,
    /// Sunlight reaching the scene, linear RGB (HDR units × π): E_sun·T·(disk above the
    /// horizon)·(disk the moon leaves visible).
    pub sun_color: Vec3,
    /// Linear RGB transmittance of direct sunlight through the atmosphere.
    pub sun_transmittance: Vec3,
    /// The Preetham sky for this sun and turbidity.
    pub sky: PreethamSky,
    /// The physical sky, with `sky.model = physical`: then it, not `sky`, gives the
    /// sky's radiance, the sunlight's colour and the clear air.
    pub physical: Option<PhysicalSky>,
    /// The sun's shadow cascades (one for a single map).
    pub shadow: ShadowCascades,
    /// Scattering and extinction of the air the shafts are made of, computed once per
    /// frame from `atmosphere` settings (or given by a library caller).
    pub medium: Coefficients,
    /// What temporal techniques may reuse from earlier frames.
    pub history: FrameHistory,
    /// How many times the renderer has drawn the sun's shadow map, this frame's draw
    /// included: it changes exactly when the map's content does, so a technique may
    /// cache what it derives from the map under it. `None` where the map's age is not
    /// known (an application's own map), and what is derived from it is redone.
    pub shadow_version: Option<u64>,
}

impl FrameInfo {
    /// Komorebi's own frame: camera, sun and medium from settings, the shadow fitted to the view.
    pub fn new(settings: &Settings, width: u32, height: u32, bounds: &Aabb, casters: &Aabb) -> Self {
        let camera = Camera::from_settings(&settings.camera, width, height);
        let sun = Sun::from_settings(&settings.sun);
        let physical = PhysicalSky::from_settings(settings);
        let a = &settings.atmosphere;
        let sun_transmittance = match &physical {
            Some(p) => p.sun_transmittance(sun.direction().as_dvec3()).as_vec3(),
            None => sunlight::sun_transmittance(a, sun.elevation_deg as f64).as_vec3(),
        };
        let sun_color = sun_transmittance * a.sun_intensity * sun.above_horizon();
        let shadow = ShadowCascades::fit(&camera, sun.direction(), bounds, casters, &settings.shadow);
        let medium = physical.as_ref().map_or_else(|| Coefficients::from_settings(a), |p| p.clear_air().with_haze(a));
        Self::from_parts(settings, (width, height), camera, sun, sun_color, shadow, medium)
            .with_sun_transmittance(sun_transmittance)
    }

    /// A frame from a caller's own camera, sun and shadow frustum: what the library
    /// entry point builds from an application's matrices. `sun_color` is the sunlight
    /// reaching the scene (already through the atmosphere).
    pub fn from_parts(
        settings: &Settings,
        (width, height): (u32, u32),
        camera: Camera,
        sun: Sun,
        sun_color: Vec3,
        shadow: ShadowCascades,
        medium: Coefficients,
    ) -> Self {
        let dir = sun.direction();
        let eclipsed = Eclipse::from_settings(&settings.sun).visible_fraction() as f32;
        FrameInfo {
            width,
            height,
            camera,
            sun,
            sun_direction: dir,
            sun_uv: camera.project_direction(dir),
            sun_in_front: camera.forward().dot(dir) > 0.0,
            sun_color: sun_color * eclipsed,
            sun_transmittance: Vec3::ONE,
            sky: PreethamSky::new(settings.atmosphere.turbidity as f64, sun.elevation_deg as f64),
            physical: PhysicalSky::from_settings(settings),
            shadow,
            medium,
            history: FrameHistory::NONE,
            shadow_version: None,
        }
    }

    fn with_sun_transmittance(mut self, t: Vec3) -> Self {
        self.sun_transmittance = t;
        self
    }

    /// `aerial_start`: distance (m) from which the forward pass applies aerial perspective;
    /// 0, or the volumetric march's reach when that technique covers the near part.
    /// `haze_drift_m`: how far the haze's noise has drifted along +x so far.
    pub fn uniforms(
        &self,
        settings: &Settings,
        time_s: f32,
        wind: f32,
        aerial_start: f32,
        haze_drift_m: f32,
    ) -> FrameUniforms {
        let vp = self.camera.view_proj();
        let sh = &settings.shadow;
        let first = self.shadow.first();
        let (zenith, horizon) = self.ambient_sky();
        let clear =
            self.physical.as_ref().map_or_else(|| Coefficients::clear_air(&settings.atmosphere), |p| p.clear_air());
        let f = |v: f64| v as f32;
        let c = &self.sky.coefficients;
        let perez = |i: usize| [f(c[0][i]), f(c[1][i]), f(c[2][i]), 0.0];
        let norm = self.sky.normalisation();
        let cos_radius = (self.sun.angular_diameter_deg.to_radians() * 0.5).cos();
        let debug = match settings.shading.debug_view {
            DebugView::None => 0.0,
            DebugView::Shadow => 1.0,
            DebugView::Albedo => 2.0,
            DebugView::Normal => 3.0,
            DebugView::Cascades => 4.0,
        };
        let (volume_count, volumes) = volume_uniforms(settings, self.sun_direction);
        let (light_count, lights) = light_uniforms(settings);
        FrameUniforms {
            view_proj: vp.to_cols_array_2d(),
            inv_view_proj: vp.inverse().to_cols_array_2d(),
            light_view_proj: first.view_proj.to_cols_array_2d(),
            camera_pos: self.camera.position.extend(self.camera.near).to_array(),
            camera_fwd: self.camera.forward().extend(self.camera.far).to_array(),
            sun_dir: self.sun_direction.extend(cos_radius).to_array(),
            sun_color: self.sun_color.extend(self.sun.above_horizon()).to_array(),
            sky_zenith: zenith.extend(0.0).to_array(),
            sky_horizon: horizon.extend(0.0).to_array(),
            shadow: [
                first.texel_size,
                sh.normal_offset,
                sh.constant_bias * first.texel_size / first.depth_range,
                sh.pcf_radius as f32,
            ],
            shading: [
                settings.shading.ambient,
                settings.shading.shininess,
                2f32.powf(settings.shading.exposure_ev),
                debug,
            ],
            viewport: [self.width as f32, self.height as f32, 1.0 / self.width as f32, 1.0 / self.height as f32],
            time: [time_s, wind, 0.0, 0.0],
            sky_perez: [perez(0), perez(1), perez(2), perez(3), perez(4)],
            sky_norm: [f(norm[0]), f(norm[1]), f(norm[2]), f(self.sky.twilight)],
            aerial_rayleigh: clear.beta_rayleigh.as_vec3().extend(aerial_start).to_array(),
            aerial_mie: clear.beta_mie.as_vec3().extend(f(clear.mie_g)).to_array(),
            sun_disk: self.sun_disk(settings),
            shadow_x: first.axis(0).to_array(),
            shadow_y: first.axis(1).to_array(),
            shadow_soft: [
                (sh.softness == ShadowSoftness::SunDisk) as u32 as f32,
                sh.sun_disk_taps as f32,
                sh.blocker_taps as f32,
                if settings.volumetric.soft_shadows { settings.volumetric.soft_shadow_taps as f32 } else { 0.0 },
            ],
            shadow_depth: [first.depth_range * first.depth_sign, first.caster_top, 0.0, 0.0],
            haze: match crate::atmosphere::HeightFog::from_settings(&settings.atmosphere) {
                Some(fog) => {
                    let h = if fog.scale_height.is_finite() { f(fog.scale_height) } else { 0.0 };
                    [f(fog.beta0), h, f(fog.base), settings.atmosphere.noise]
                }
                None => [0.0; 4],
            },
            haze_noise: [haze_drift_m, 0.0, 0.0, 1.0 / settings.atmosphere.noise_scale_m],
            volume_count,
            volumes,
            light_count,
            lights,
            cascade_count: [self.shadow.count as f32, 0.0, 0.0, 0.0],
            cascades: self.shadow.uniforms(),
            sky_physical: self.physical.as_ref().map_or([0.0; 4], |p| {
                [f(p.eye_km), f(p.atm.bottom_km), crate::passes::atmosphere::aerial_range_km(&self.camera), 0.0]
            }),
        }
    }

    /// The `sun_disk` uniform: the disk's angular radius and the eclipse, the moon placed
    /// along the shadow map's axes.
    fn sun_disk(&self, settings: &Settings) -> [f32; 4] {
        let radius = (self.sun.angular_diameter_deg.to_radians() * 0.5).tan();
        let eclipse = Eclipse::from_settings(&settings.sun);
        let (x, y) = (self.shadow.first().axis(0).truncate(), self.shadow.first().axis(1).truncate());
        let moon = if eclipse.magnitude > 0.0 {
            let m = eclipse.moon_offset(self.sun_direction.as_dvec3()).as_vec3();
            Vec2::new(m.dot(x), m.dot(y))
        } else {
            Vec2::splat(8.0)
        };
        [radius, eclipse.visible_fraction() as f32, moon.x, moon.y]
    }

    /// Sky radiance at the zenith and averaged around the horizon: the ambient light's
    /// hemisphere colours.
    pub fn ambient_sky(&self) -> (Vec3, Vec3) {
        let to_sun = self.sun_direction.as_dvec3();
        let radiance = |dir: DVec3| match &self.physical {
            Some(p) => p.radiance(dir, to_sun),
            None => self.sky.radiance(dir, to_sun),
        };
        let zenith = radiance(DVec3::Y);
        let horizon = (0..8)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 8.0;
                radiance(DVec3::new(a.cos(), 0.05, a.sin()).normalize())
            })
            .sum::<DVec3>()
            / 8.0;
        let night = DVec3::new(0.0004, 0.0006, 0.0012);
        ((zenith + night).as_vec3(), (horizon + night).as_vec3())
    }
}

/// Fits the sun's orthographic frustum to the camera's view out to `max_distance`: the
/// single map of `shadow.cascades = 1`, which is [`cascades::fit_slice`] over the whole
/// range.
pub fn fit_shadow(
    camera: &Camera,
    to_sun: Vec3,
    bounds: &Aabb,
    casters: &Aabb,
    settings: &crate::settings::ShadowSettings,
) -> ShadowFrustum {
    let slice = cascades::ViewSlice { from: 0.0, to: settings.max_distance.min(camera.far), quantize: false };
    cascades::fit_slice(camera, to_sun, bounds, casters, settings.resolution, slice)
}
