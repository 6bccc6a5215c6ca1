//! The sandbox's rendering and window (feature `app`): the fluid as raw particles, as point
//! splats of its free surface or as the marching-cubes iso-surface of its colour field
//! (Müller et al. 2003, section 4), switchable live; colours by speed, density error or
//! pressure; rigid bodies with their collider shapes; a light with shadows, a floor and the
//! container's frame; egui panels, keys and an orbit camera; offscreen screenshots.
//!
//! - [`FluidViewPlugin`]: the render layer alone (no window, no UI), for any Bevy app that has
//!   the render plugins; it draws every fluid entity of [`crate::plugin::FluidPlugin`].
//! - [`SandboxAppPlugin`]: the game around it (camera, stage, panels, keys, export).
//! - `shot` (native only): renders a scene offscreen into PNGs (tests, README images,
//!   `tidepool shot`).
//!
//! Each fluid gets two view entities: one with [`splat::SplatInstances`] (one instanced draw
//! call), one with the surface mesh (a Bevy mesh updated in place). What a mode does not show
//! costs nothing: the surface is only extracted in [`RenderMode::Surface`], the splats are
//! only filled in the other modes.

pub mod bench;
pub mod colour;
#[cfg(not(target_arch = "wasm32"))]
pub mod shot;
pub mod splat;
mod stage;
mod ui;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use stage::{BodyView, StagePlugin, frame_camera, scene_camera, shape_mesh, tonemapping};
pub use ui::{HelpShown, KEYS, SandboxAppPlugin, SceneFiles};

use crate::plugin::FluidState;
use crate::sph::Fluid;
use crate::surface::{SurfaceMesh, SurfaceMesher};
use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::NoFrustumCulling;
use bevy::mesh::{Indices, PrimitiveTopology, VertexAttributeValues};
use bevy::prelude::*;
use rayon::prelude::*;
use splat::{SplatInstance, SplatInstances};

/// The types a user of the render layer needs.
pub mod prelude {
    pub use super::{ColourMode, FluidViewPlugin, RenderMode, SandboxAppPlugin, ViewSettings};
}

/// The renderer's name as a user knows it: WebGL2 or WebGPU in the browser, the native API
/// (Vulkan, Metal, ...) elsewhere, with the adapter (e.g. `llvmpipe` for Mesa's software one).
pub(crate) fn backend_name(info: &bevy::render::renderer::RenderAdapterInfo) -> String {
    let api = match info.backend.to_str() {
        "gl" if cfg!(target_arch = "wasm32") => "WebGL2",
        "gl" => "OpenGL",
        "webgpu" => "WebGPU",
        "vulkan" => "Vulkan",
        "metal" => "Metal",
        "dx12" => "DirectX 12",
        other => other,
    };
    if info.name.is_empty() {
        api.to_string()
    } else {
        format!("{api} ({})", info.name)
    }
}

/// How the fluids are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum RenderMode {
    /// Every particle as a small ball.
    Particles,
    /// Point splats of the free surface: surface particles (|n| > l) as discs facing −n
    /// (eq. 24), isolated particles as droplets (the paper's figure 4).
    Splats,
    /// The marching-cubes iso-surface of the colour field c_S (eq. 15), smooth normals from
    /// its gradient: the mode that looks like water, the default.
    #[default]
    Surface,
    /// Every particle, the surface particles highlighted.
    SurfaceParticles,
}

impl RenderMode {
    /// All modes, in the order of the keys 1-4.
    pub const ALL: [RenderMode; 4] = [
        RenderMode::Particles,
        RenderMode::Splats,
        RenderMode::Surface,
        RenderMode::SurfaceParticles,
    ];

    /// The mode's name on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            RenderMode::Particles => "particles",
            RenderMode::Splats => "splats",
            RenderMode::Surface => "surface",
            RenderMode::SurfaceParticles => "surface-particles",
        }
    }

    /// The mode called `name` (see [`RenderMode::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// What the fluids' colour shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ColourMode {
    /// Water: one tint ([`colour::WATER`]).
    #[default]
    Water,
    /// Speed |v|, from 0 to [`ViewSettings::speed_range`].
    Speed,
    /// Density error (ρ − ρ0)/ρ0, ± [`ViewSettings::density_error_range`].
    DensityError,
    /// The physical pressure (every solver's, see `sph::pressure`), from 0 to
    /// [`ViewSettings::pressure_range`].
    Pressure,
}

impl ColourMode {
    /// All colour modes.
    pub const ALL: [ColourMode; 4] = [
        ColourMode::Water,
        ColourMode::Speed,
        ColourMode::DensityError,
        ColourMode::Pressure,
    ];

    /// The colour mode's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ColourMode::Water => "water",
            ColourMode::Speed => "speed",
            ColourMode::DensityError => "density-error",
            ColourMode::Pressure => "pressure",
        }
    }

    /// The colour mode called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// What the render layer shows; edit it at any time (the panel and keys do).
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct ViewSettings {
    /// How the fluids are drawn.
    pub mode: RenderMode,
    /// What their colour shows.
    pub colour: ColourMode,
    /// The speed at the top of the speed ramp, m/s.
    pub speed_range: f32,
    /// The density error at the ends of its ramp (0.05: ±5 %).
    pub density_error_range: f32,
    /// The pressure at the top of its ramp, Pa (default 4000: the hydrostatic pressure 41 cm
    /// under water).
    pub pressure_range: f32,
    /// Marching-cubes cell as a fraction of h (default 0.5).
    pub surface_cell: f32,
    /// Taubin smoothing pairs on the surface mesh (0: none).
    pub smoothing: u32,
    /// Splat radius as a fraction of the particle spacing (surface discs).
    pub splat_scale: f32,
}

impl Default for ViewSettings {
    fn default() -> Self {
        Self {
            mode: RenderMode::default(),
            colour: ColourMode::default(),
            speed_range: 2.0,
            density_error_range: 0.05,
            pressure_range: 4000.0,
            surface_cell: 0.5,
            smoothing: 0,
            splat_scale: 0.8,
        }
    }
}

/// Draws the fluid entities: splats and the surface mesh, in `PostUpdate` (after the
/// fluids stepped in `FixedUpdate`).
pub struct FluidViewPlugin;

/// The render layer's systems (in `PostUpdate`, before transform propagation).
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FluidViewSystems {
    /// View entities for new fluids, removal of those whose fluid is gone.
    Attach,
    /// Splat instances and surface meshes from the particle state.
    Update,
}

impl Plugin for FluidViewPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<ViewSettings>()
            .add_plugins(splat::SplatPlugin)
            .configure_sets(
                PostUpdate,
                (FluidViewSystems::Attach, FluidViewSystems::Update)
                    .chain()
                    .before(TransformSystems::Propagate),
            )
            .add_systems(
                PostUpdate,
                (
                    (despawn_orphan_views, attach_views).in_set(FluidViewSystems::Attach),
                    (update_splats, update_surfaces).in_set(FluidViewSystems::Update),
                ),
            );
    }
}

/// The splat entity of a fluid.
#[derive(Component, Clone, Copy, Debug)]
pub struct SplatView {
    /// The fluid entity it draws.
    pub fluid: Entity,
}

/// The surface entity of a fluid, with its marching-cubes workspace.
#[derive(Component, Clone, Debug)]
pub struct SurfaceView {
    /// The fluid entity it draws.
    pub fluid: Entity,
    /// The mesher (its settings follow [`ViewSettings`]).
    pub mesher: SurfaceMesher,
    /// The surface last drawn.
    pub mesh: SurfaceMesh,
    values: Vec<f32>,
}

/// The water's surface material: tinted, semi-transparent, glossy.
fn water_material() -> StandardMaterial {
    StandardMaterial {
        base_color: Color::srgba(1.0, 1.0, 1.0, 0.7),
        alpha_mode: AlphaMode::Blend,
        perceptual_roughness: 0.08,
        reflectance: 0.5,
        // Blended without depth writes: drawing the far side's triangles too would mix them
        // into the near side in triangle order. The mesh faces outwards (counter-clockwise).
        ..default()
    }
}

fn empty_surface_mesh() -> Mesh {
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::MAIN_WORLD | RenderAssetUsages::RENDER_WORLD,
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, Vec::<[f32; 3]>::new())
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, Vec::<[f32; 3]>::new())
    .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, Vec::<[f32; 4]>::new())
    .with_inserted_indices(Indices::U32(Vec::new()))
}

/// Views whose fluid is gone (a scene reload) go too.
fn despawn_orphan_views(
    mut commands: Commands,
    fluids: Query<(), With<FluidState>>,
    splat_views: Query<(Entity, &SplatView)>,
    surface_views: Query<(Entity, &SurfaceView)>,
) {
    let orphans = splat_views
        .iter()
        .map(|(e, v)| (e, v.fluid))
        .chain(surface_views.iter().map(|(e, v)| (e, v.fluid)));
    for (e, fluid) in orphans {
        if !fluids.contains(fluid) {
            commands.entity(e).despawn();
        }
    }
}

fn attach_views(
    mut commands: Commands,
    new_fluids: Query<(Entity, &FluidState), Added<FluidState>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut quad: Local<Option<Handle<Mesh>>>,
) {
    for (fluid, state) in &new_fluids {
        let quad = quad
            .get_or_insert_with(|| meshes.add(splat::quad_mesh()))
            .clone();
        commands.spawn((
            Name::new("splats"),
            SplatView { fluid },
            SplatInstances::default(),
            splat::SplatDraw,
            Mesh3d(quad),
            Transform::IDENTITY,
            Visibility::Visible,
        ));
        commands.spawn((
            Name::new("surface"),
            SurfaceView {
                fluid,
                mesher: SurfaceMesher::for_fluid(&state.0),
                mesh: SurfaceMesh::default(),
                values: Vec::new(),
            },
            Mesh3d(meshes.add(empty_surface_mesh())),
            MeshMaterial3d(materials.add(water_material())),
            Transform::IDENTITY,
            Visibility::Hidden,
            // The mesh changes every frame; its bounds computed once would cull it wrongly.
            NoFrustumCulling,
        ));
    }
}

/// The particle quantity a colour mode shows, mapped to 0..1 (sequential) or −1..1
/// (diverging), for particle `i`.
fn colour_value(fluid: &Fluid, pressure: &[f32], settings: &ViewSettings, i: usize) -> f32 {
    let p = &fluid.particles;
    let rho0 = fluid.params().rest_density;
    match settings.colour {
        ColourMode::Water => 0.0,
        ColourMode::Speed => p.velocity[i].length() / settings.speed_range,
        ColourMode::DensityError => (p.density[i] - rho0) / rho0 / settings.density_error_range,
        ColourMode::Pressure => pressure[i] / settings.pressure_range,
    }
}

/// The colour of a value from [`colour_value`] in the current colour mode.
fn colour_of(settings: &ViewSettings, value: f32) -> [u8; 4] {
    match settings.colour {
        ColourMode::Water => colour::WATER,
        ColourMode::Speed | ColourMode::Pressure => colour::sequential(value),
        ColourMode::DensityError => colour::diverging(value),
    }
}

/// A particle with less than this fraction of the rest density has few neighbours: drawn as
/// a droplet in splat mode (a lone particle's own share is about a fifth of ρ0 at h = 2s).
pub const DROPLET_DENSITY: f32 = 0.55;

/// The splats `mode` draws for `fluid`, into `out` (cleared first, memory kept), the
/// pressure colour from the particles' own pressure.
pub fn fill_splats(fluid: &Fluid, settings: &ViewSettings, out: &mut Vec<SplatInstance>) {
    fill_splats_with(fluid, &fluid.particles.pressure, settings, out);
}

/// The pressure the colour mode shows for `fluid`: at the walls of its container, the water's
/// pressure extrapolated from farther in ([`crate::sph::wall_pressure`]); only computed in
/// the pressure colour mode (else empty).
fn shown_pressure(
    fluid: &Fluid,
    container: Option<&crate::plugin::FluidContainer>,
    settings: &ViewSettings,
) -> Vec<f32> {
    match (settings.colour, container) {
        (ColourMode::Pressure, Some(c)) => {
            crate::sph::wall_pressure::extrapolated_pressure(fluid, &c.0)
        }
        (ColourMode::Pressure, None) => fluid.particles.pressure.clone(),
        _ => Vec::new(),
    }
}

/// [`fill_splats`] with the pressure colour from `pressure` (one value per particle).
pub fn fill_splats_with(
    fluid: &Fluid,
    pressure: &[f32],
    settings: &ViewSettings,
    out: &mut Vec<SplatInstance>,
) {
    out.clear();
    let p = &fluid.particles;
    let s = fluid.params().spacing;
    let rho0 = fluid.params().rest_density;
    let ball = |i: usize, radius: f32, colour: [u8; 4]| SplatInstance {
        centre: p.position[i].to_array(),
        radius,
        normal: [0.0, 1.0, 0.0],
        oriented: 0.0,
        colour,
    };
    match settings.mode {
        RenderMode::Surface => {}
        RenderMode::Particles => {
            out.par_extend((0..p.len()).into_par_iter().map(|i| {
                ball(
                    i,
                    0.5 * s,
                    colour_of(settings, colour_value(fluid, pressure, settings, i)),
                )
            }));
        }
        RenderMode::SurfaceParticles => {
            out.par_extend((0..p.len()).into_par_iter().map(|i| {
                if p.surface[i] {
                    ball(i, 0.5 * s, colour::SURFACE_HIGHLIGHT)
                } else {
                    let c = colour_of(settings, colour_value(fluid, pressure, settings, i));
                    // Interior particles dimmed and smaller, so the surface layer stands out.
                    let [r, g, b, _] = c.map(|b| (b as u32 * 3 / 5) as u8);
                    ball(i, 0.3 * s, [r, g, b, c[3]])
                }
            }));
        }
        RenderMode::Splats => {
            out.par_extend((0..p.len()).into_par_iter().filter_map(|i| {
                let c = colour_of(settings, colour_value(fluid, pressure, settings, i));
                if p.density[i] < DROPLET_DENSITY * rho0 {
                    Some(ball(i, 0.5 * s, c))
                } else if p.surface[i] {
                    // −n points out of the fluid (n = ∇c_S points in, eq. 24).
                    let n = (-p.normal[i]).normalize_or(Vec3::Y);
                    Some(SplatInstance {
                        centre: p.position[i].to_array(),
                        radius: settings.splat_scale * s,
                        normal: n.to_array(),
                        oriented: 1.0,
                        colour: c,
                    })
                } else {
                    None
                }
            }));
        }
    }
}

fn update_splats(
    settings: Res<ViewSettings>,
    fluids: Query<(Ref<FluidState>, Option<&crate::plugin::FluidContainer>)>,
    // Disjoint from the surface views' query (both write Visibility).
    mut views: Query<(&SplatView, &mut SplatInstances, &mut Visibility), Without<SurfaceView>>,
) {
    for (view, mut splats, mut visibility) in &mut views {
        let Ok((state, container)) = fluids.get(view.fluid) else {
            continue;
        };
        let shown = settings.mode != RenderMode::Surface;
        visibility.set_if_neq(if shown {
            Visibility::Visible
        } else {
            Visibility::Hidden
        });
        if !shown {
            if !splats.0.is_empty() {
                splats.0.clear();
            }
            continue;
        }
        if state.is_changed() || settings.is_changed() || splats.0.is_empty() {
            let pressure = shown_pressure(&state.0, container, &settings);
            fill_splats_with(&state.0, &pressure, &settings, &mut splats.0);
        }
    }
}

fn update_surfaces(
    settings: Res<ViewSettings>,
    fluids: Query<(Ref<FluidState>, Option<&crate::plugin::FluidContainer>)>,
    mut views: Query<(&mut SurfaceView, &Mesh3d, &mut Visibility)>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    for (mut view, mesh3d, mut visibility) in &mut views {
        let Ok((state, container)) = fluids.get(view.fluid) else {
            continue;
        };
        if settings.mode != RenderMode::Surface {
            visibility.set_if_neq(Visibility::Hidden);
            continue;
        }
        let stale = state.is_changed() || settings.is_changed() || view.mesh.triangles.is_empty();
        if !stale {
            continue;
        }
        let view = &mut *view;
        let fluid = &state.0;
        view.mesher.mesher.cell = settings.surface_cell * fluid.kernels().h;
        view.mesher.smoothing = settings.smoothing;
        view.mesher.mesh(fluid, &mut view.mesh);
        let pressure = shown_pressure(fluid, container, &settings);
        surface_values(
            fluid,
            &pressure,
            &settings,
            &view.mesher,
            &view.mesh,
            &mut view.values,
        );
        visibility.set_if_neq(if view.mesh.triangles.is_empty() {
            Visibility::Hidden
        } else {
            Visibility::Visible
        });
        if let Some(mut mesh) = meshes.get_mut(&mesh3d.0) {
            write_mesh(&mut mesh, &view.mesh, &view.values, &settings);
        }
    }
}

/// The colour-mode quantity at each surface vertex: Shepard-normalised SPH interpolation of
/// the particles' values (eq. 2 over the colour field's grid).
fn surface_values(
    fluid: &Fluid,
    pressure: &[f32],
    settings: &ViewSettings,
    mesher: &SurfaceMesher,
    mesh: &SurfaceMesh,
    out: &mut Vec<f32>,
) {
    out.clear();
    if settings.colour == ColourMode::Water {
        return;
    }
    let field = mesher.field();
    out.par_extend(
        mesh.positions
            .par_iter()
            .map(|&x| field.interpolate(x, |i| colour_value(fluid, pressure, settings, i))),
    );
}

/// Copies `m` into the Bevy mesh in place: the attribute vectors are cleared and refilled,
/// so their memory is reused from frame to frame.
fn write_mesh(out: &mut Mesh, m: &SurfaceMesh, values: &[f32], settings: &ViewSettings) {
    if let Ok(VertexAttributeValues::Float32x3(v)) = out.try_attribute_mut(Mesh::ATTRIBUTE_POSITION)
    {
        v.clear();
        v.extend(m.positions.iter().map(|p| p.to_array()));
    }
    if let Ok(VertexAttributeValues::Float32x3(v)) = out.try_attribute_mut(Mesh::ATTRIBUTE_NORMAL) {
        v.clear();
        v.extend(m.normals.iter().map(|n| n.to_array()));
    }
    if let Ok(VertexAttributeValues::Float32x4(v)) = out.try_attribute_mut(Mesh::ATTRIBUTE_COLOR) {
        v.clear();
        if values.len() == m.positions.len() {
            v.extend(
                values
                    .iter()
                    .map(|&x| colour::to_linear(colour_of(settings, x))),
            );
        } else {
            v.resize(m.positions.len(), colour::to_linear(colour::WATER));
        }
    }
    if let Ok(Indices::U32(v)) = out.try_indices_mut() {
        v.clear();
        v.extend(m.triangles.iter().flatten());
    }
}
