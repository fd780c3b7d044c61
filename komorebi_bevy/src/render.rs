//! The render-world side: one [`LightShafts`] per camera, and the pass that runs it in
//! Bevy's `Core3d` schedule on Bevy's own encoder, device and textures.
//!
//! In: the view's post-process source (`ViewTarget::main_texture_view`), its depth
//! (`ViewDepthStencilTexture`), its matrices (`ExtractedView`), the exposure
//! (`ExtractedCamera`), the first shadowed directional light of the view
//! (`ExtractedDirectionalLight` through `ViewLightEntities`) and its cascades in
//! `ViewShadowBindings`' depth array. Out: L = L₀·T + L_in in the post-process
//! destination, which then becomes the view's main texture.

use crate::inputs::{self, InputError};
use crate::KomorebiShafts;
use bevy::ecs::entity::EntityHashMap;
use bevy::pbr::{ExtractedDirectionalLight, LightEntity, ViewLightEntities, ViewShadowBindings};
use bevy::prelude::*;
use bevy::render::camera::ExtractedCamera;
use bevy::render::diagnostic::RecordDiagnostics;
use bevy::render::renderer::{RenderContext, RenderDevice, RenderQueue, ViewQuery};
use bevy::render::view::{ExtractedView, Msaa, ViewDepthStencilTexture, ViewTarget};
use komorebi::{AppFrame, CascadeInput, Cascades, DepthConvention, LibraryError, LightShafts, ShadowInput};

/// The name of Komorebi's pass in Bevy's render diagnostics (`RenderDiagnosticsPlugin`:
/// `render/komorebi/elapsed_gpu`).
pub const DIAGNOSTIC_NAME: &str = "komorebi";

/// Why a view drew no shafts this frame; logged once per change.
#[derive(Debug, thiserror::Error)]
enum ViewError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Library(#[from] LibraryError),
    #[error("the camera renders with {0:?}; Komorebi reads single-sampled depth: put `Msaa::Off` on the camera")]
    Msaa(Msaa),
    #[error("no directional light with shadows reaches this camera: spawn a `DirectionalLight` with `shadow_maps_enabled: true`")]
    NoSun,
}

/// One camera's shafts and what it bound them to.
struct ViewShafts {
    shafts: LightShafts,
    options: komorebi::ShaftOptions,
    /// A single-layer view of the shadow array, and a depth-only view of the camera's
    /// depth, each made once per texture: Bevy makes new views of both every frame, and
    /// a new view would rebind (and reallocate) every frame.
    shadow: Option<(wgpu::Texture, wgpu::TextureView)>,
    depth: Option<(wgpu::Texture, wgpu::TextureView)>,
    /// The cascades after the first, refilled each frame without allocating.
    cascades: Vec<CascadeInput>,
    /// The last error logged, so a lasting one is logged once.
    last_error: Option<String>,
}

/// Every camera's shafts, by render-world view entity.
#[derive(Resource, Default)]
pub struct KomorebiViews {
    views: EntityHashMap<ViewShafts>,
    /// The last error of a camera whose shafts could not be built, logged once.
    failed: Option<String>,
}

impl KomorebiViews {
    /// How many cameras hold shafts now (for tests and diagnostics).
    pub fn len(&self) -> usize {
        self.views.len()
    }

    /// Whether no camera holds shafts.
    pub fn is_empty(&self) -> bool {
        self.views.is_empty()
    }
}

/// Drops the shafts of cameras that no longer have a [`KomorebiShafts`].
pub fn forget_removed_views(mut views: ResMut<KomorebiViews>, cameras: Query<(), With<KomorebiShafts>>) {
    views.views.retain(|entity, _| cameras.contains(*entity));
}

/// The view's components the pass reads.
type ViewItems = (
    &'static ViewTarget,
    &'static ViewDepthStencilTexture,
    &'static ExtractedView,
    &'static ExtractedCamera,
    &'static Msaa,
    &'static KomorebiShafts,
    Option<&'static ViewShadowBindings>,
    Option<&'static ViewLightEntities>,
);

/// Komorebi's pass for the current view, in `Core3dSystems::EarlyPostProcess`: after the
/// main pass and Bevy's volumetric fog, before tonemapping.
#[allow(clippy::too_many_arguments)]
pub fn komorebi_pass(
    view: ViewQuery<ViewItems>,
    lights: Query<&ExtractedDirectionalLight>,
    light_entities: Query<&LightEntity>,
    mut views: ResMut<KomorebiViews>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    mut ctx: RenderContext,
) {
    let entity = view.entity();
    let items = view.into_inner();
    let (device, queue) = (device.wgpu_device(), &**queue);
    let settings = items.5;
    if !views.views.contains_key(&entity) {
        match LightShafts::new(device, queue, &settings.options, items.0.main_texture_format()) {
            Ok(shafts) => views.views.insert(entity, ViewShafts::new(shafts, settings)),
            Err(e) => return log_once(&mut views.failed, &ViewError::Library(e)),
        };
    }
    let state = views.views.get_mut(&entity).expect("inserted above");
    if let Err(e) = state.follow(device, queue, settings, items.0.main_texture_format()) {
        return log_once(&mut state.last_error, &e);
    }
    let diagnostics = ctx.diagnostic_recorder();
    let diagnostics = diagnostics.as_deref();
    let span = diagnostics.time_span(ctx.command_encoder(), DIAGNOSTIC_NAME);
    let result = state.record(device, queue, ctx.command_encoder(), &items, entity, (&lights, &light_entities));
    span.end(ctx.command_encoder());
    match result {
        // The shafts are in the other main texture: make it the view's.
        Ok(()) => {
            items.0.post_process_write();
            state.last_error = None;
        }
        Err(e) => log_once(&mut state.last_error, &e),
    }
}

fn log_once(last: &mut Option<String>, e: &ViewError) {
    let message = e.to_string();
    if last.as_deref() != Some(&message) {
        error!("Komorebi draws no shafts on this camera: {message}");
        *last = Some(message);
    }
}

impl ViewShafts {
    fn new(shafts: LightShafts, settings: &KomorebiShafts) -> Self {
        ViewShafts {
            shafts,
            options: settings.options.clone(),
            shadow: None,
            depth: None,
            cascades: Vec::with_capacity(komorebi::frame::MAX_CASCADES),
            last_error: None,
        }
    }

    /// Follows the camera's component and its main textures: a new technique, or a new
    /// format (the camera's `Hdr` switched on or off), builds new shafts; other options
    /// are set on the current ones.
    fn follow(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &KomorebiShafts,
        format: wgpu::TextureFormat,
    ) -> Result<(), ViewError> {
        let same_format = format == self.shafts.output_format();
        if settings.options == self.options && same_format {
            return Ok(());
        }
        if settings.options.technique == self.options.technique && same_format {
            self.shafts.set_options(&settings.options)?;
        } else {
            self.shafts = LightShafts::new(device, queue, &settings.options, format)?;
        }
        self.options.clone_from(&settings.options);
        Ok(())
    }

    /// Records the shafts from the view's main texture into the other one.
    fn record(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        items: &<ViewItems as bevy::ecs::query::QueryData>::Item<'_, '_>,
        view_entity: Entity,
        (lights, light_entities): (&Query<&ExtractedDirectionalLight>, &Query<&LightEntity>),
    ) -> Result<(), ViewError> {
        let (target, depth, view, camera, msaa, settings, shadow_bindings, light_views) = items;
        if **msaa != Msaa::Off {
            return Err(ViewError::Msaa(**msaa));
        }
        let camera_input =
            inputs::camera(view.clip_from_view, view.world_from_view.to_matrix(), settings.sky_distance_m)?;
        let (Some(shadow_bindings), Some(light_views)) = (shadow_bindings, light_views) else {
            return Err(ViewError::NoSun);
        };
        // The first directional light whose cascades this view renders: its cascade 0
        // is layer 0 of the directional array.
        let light = light_views
            .lights
            .iter()
            .filter_map(|e| match light_entities.get(*e) {
                Ok(LightEntity::Directional { light_entity, cascade_index: 0 }) => lights.get(*light_entity).ok(),
                _ => None,
            })
            .next()
            .ok_or(ViewError::NoSun)?;
        let matrices = light.cascades.get(&view_entity).ok_or(ViewError::NoSun)?;
        let clip_from_world = matrices.iter().map(|c| c.clip_from_world);
        let first = inputs::cascades(clip_from_world, &light.cascade_shadow_config.bounds, &mut self.cascades)?;
        let sun = inputs::sun(light.transform.back().into(), light.color.to_vec3(), light.illuminance, camera.exposure);
        let array = &shadow_bindings.directional_light_depth_texture;
        let layer_0 = wgpu::TextureViewDescriptor {
            label: Some("komorebi shadow cascade 0"),
            dimension: Some(wgpu::TextureViewDimension::D2),
            base_array_layer: 0,
            array_layer_count: Some(1),
            ..DEPTH_ONLY
        };
        let map = kept_view(&mut self.shadow, array, &layer_0);
        let depth_view = kept_view(&mut self.depth, &depth.attachment.texture.texture, &DEPTH_ONLY);
        let bounds = &light.cascade_shadow_config.bounds;
        let frame = AppFrame {
            color: target.main_texture_view(),
            depth: depth_view,
            camera: camera_input,
            shadow: ShadowInput {
                map,
                light_view_proj: first,
                depth: DepthConvention::Reversed,
                cascades: Cascades {
                    rest: &self.cascades,
                    first_far_bound: bounds.first().copied().unwrap_or(f32::INFINITY),
                    overlap: light.cascade_shadow_config.overlap_proportion.clamp(0.0, 0.5),
                },
            },
            sun,
            output: target.main_texture_other_view(),
        };
        self.shafts.render(device, queue, encoder, &frame)?;
        Ok(())
    }
}

const DEPTH_ONLY: wgpu::TextureViewDescriptor<'static> = wgpu::TextureViewDescriptor {
    label: Some("komorebi depth"),
    format: None,
    dimension: None,
    usage: None,
    aspect: wgpu::TextureAspect::DepthOnly,
    base_mip_level: 0,
    mip_level_count: None,
    base_array_layer: 0,
    array_layer_count: None,
};

/// A view of `texture`, kept while the texture is the same one.
fn kept_view<'a>(
    kept: &'a mut Option<(wgpu::Texture, wgpu::TextureView)>,
    texture: &wgpu::Texture,
    desc: &wgpu::TextureViewDescriptor,
) -> &'a wgpu::TextureView {
    if kept.as_ref().is_none_or(|(t, _)| t != texture) {
        *kept = Some((texture.clone(), texture.create_view(desc)));
    }
    &kept.as_ref().expect("made above").1
}
