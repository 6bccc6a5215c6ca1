//! The game around the render layer: an orbit camera that frames each new container, keys,
//! an egui panel (render and colour modes, ranges, surface settings, stats), pause, throwing
//! balls, and exporting the surface (OBJ) and particles (PLY).
//!
//! Keys: 1-4 render modes, C colour modes, Space pause, . one step while paused, R reset, T tool
//! (orbit, push, pull, stir, pour, drain: left drag in the water uses it), E export, B throw a ball, F frame
//! the container; drag with the right mouse button (or the left one without a tool) to orbit,
//! wheel to zoom.

use super::{ColourMode, FluidViewPlugin, RenderMode, StagePlugin, ViewSettings, scene_camera};
use crate::plugin::tools::{FluidTool, ThrowShape, Throwable, ToolAction, throw, water_hit};
use crate::plugin::{
    ActiveScene, FluidClock, FluidContainer, FluidReport, FluidSceneRoot, FluidState, SlowMotion,
};
use crate::surface::{SurfaceMesh, SurfaceMesher};
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy::render::view::NoIndirectDrawing;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use std::path::PathBuf;

/// The windowed sandbox: [`FluidViewPlugin`], [`StagePlugin`], egui, camera and controls.
/// Add it after `DefaultPlugins` and [`crate::plugin::SandboxPlugins`].
pub struct SandboxAppPlugin {
    /// Where the export key writes (default `exports`).
    pub export_dir: PathBuf,
}

impl Default for SandboxAppPlugin {
    fn default() -> Self {
        Self {
            export_dir: PathBuf::from("exports"),
        }
    }
}

impl Plugin for SandboxAppPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins((FluidViewPlugin, StagePlugin, EguiPlugin::default()))
            .insert_resource(Export {
                dir: self.export_dir.clone(),
                requested: false,
                count: 0,
                last: None,
                meshers: Vec::new(),
                mesh: SurfaceMesh::default(),
            })
            // The sandbox slows its clock down rather than stall when the machine cannot keep
            // up (the panel's "slow motion" badge).
            .init_resource::<SlowMotion>()
            .init_resource::<FluidTool>()
            .init_resource::<ToolSelection>()
            .init_resource::<ResetRequested>()
            .init_resource::<Throwable>()
            .add_systems(Startup, spawn_camera)
            .add_systems(
                Update,
                (
                    keys,
                    pick_tool,
                    orbit,
                    use_tool,
                    frame_new_containers,
                    throw_ball,
                    export.run_if(export_requested),
                    reset.run_if(reset_requested),
                    open_picked_scene.run_if(scene_picked),
                )
                    .chain(),
            )
            .add_systems(EguiPrimaryContextPass, panel);
    }
}

/// The orbit camera's state.
#[derive(Component, Clone, Copy, Debug)]
pub struct OrbitCamera {
    /// The point it looks at.
    pub focus: Vec3,
    /// Distance from the focus, metres.
    pub distance: f32,
    /// Rotation about y, radians.
    pub yaw: f32,
    /// Elevation, radians.
    pub pitch: f32,
}

impl OrbitCamera {
    fn from_transform(t: &Transform, focus: Vec3) -> Self {
        let d = t.translation - focus;
        Self {
            focus,
            distance: d.length(),
            yaw: d.x.atan2(d.z),
            pitch: (d.y / d.length().max(1e-6)).asin(),
        }
    }

    fn transform(&self) -> Transform {
        let dir = Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        );
        Transform::from_translation(self.focus + dir * self.distance)
            .looking_at(self.focus, Vec3::Y)
    }
}

fn spawn_camera(mut commands: Commands) {
    let t = Transform::from_xyz(0.4, 0.8, 2.0).looking_at(Vec3::new(0.0, 0.2, 0.0), Vec3::Y);
    commands.spawn((
        Camera3d::default(),
        t,
        OrbitCamera::from_transform(&t, Vec3::new(0.0, 0.2, 0.0)),
        // The splats draw with plain (not indirect) instanced draws.
        NoIndirectDrawing,
    ));
}

fn frame_new_containers(
    containers: Query<&FluidContainer, Added<FluidContainer>>,
    scene: Option<Res<ActiveScene>>,
    mut cameras: Query<(&mut Transform, &mut OrbitCamera, &mut Projection)>,
) {
    let Some(c) = containers.iter().last() else {
        return;
    };
    let scene = scene.as_deref().map(|s| &s.0);
    for (mut t, mut orbit, mut projection) in &mut cameras {
        let (framed, fov) = scene_camera(scene, &c.0);
        *t = framed;
        if let Projection::Perspective(p) = &mut *projection {
            p.fov = fov;
        }
        *orbit = OrbitCamera::from_transform(&t, look_at(scene, &c.0));
    }
}

/// What the camera orbits: the scene camera's target, or the container's centre.
fn look_at(scene: Option<&crate::scene::Scene>, c: &crate::sph::BoxContainer) -> Vec3 {
    scene
        .and_then(|s| s.camera.as_ref())
        .map(|c| Vec3::from_array(c.look_at))
        .unwrap_or(0.5 * (c.min + c.max))
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut settings: ResMut<ViewSettings>,
    mut clock: ResMut<FluidClock>,
    mut export: ResMut<Export>,
    containers: Query<&FluidContainer>,
    scene: Option<Res<ActiveScene>>,
    mut cameras: Query<(&mut Transform, &mut OrbitCamera)>,
) {
    let modes = [
        (KeyCode::Digit1, RenderMode::Particles),
        (KeyCode::Digit2, RenderMode::Splats),
        (KeyCode::Digit3, RenderMode::Surface),
        (KeyCode::Digit4, RenderMode::SurfaceParticles),
    ];
    for (key, mode) in modes {
        if input.just_pressed(key) {
            settings.mode = mode;
        }
    }
    if input.just_pressed(KeyCode::KeyC) {
        let k = ColourMode::ALL
            .iter()
            .position(|c| *c == settings.colour)
            .unwrap_or(0);
        settings.colour = ColourMode::ALL[(k + 1) % ColourMode::ALL.len()];
    }
    if input.just_pressed(KeyCode::Space) {
        clock.paused = !clock.paused;
    }
    if input.just_pressed(KeyCode::Period) && clock.paused {
        clock.step_once = true;
    }
    if input.just_pressed(KeyCode::KeyE) {
        export.requested = true;
    }
    if input.just_pressed(KeyCode::KeyF)
        && let Some(c) = containers.iter().next()
    {
        let scene = scene.as_deref().map(|s| &s.0);
        for (mut t, mut orbit) in &mut cameras {
            *t = scene_camera(scene, &c.0).0;
            *orbit = OrbitCamera::from_transform(&t, look_at(scene, &c.0));
        }
    }
}

fn orbit(
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    mut contexts: EguiContexts,
    mut cameras: Query<(&mut Transform, &mut OrbitCamera)>,
    selection: Res<ToolSelection>,
) {
    if let Ok(ctx) = contexts.ctx_mut()
        && (ctx.egui_wants_pointer_input() || ctx.is_pointer_over_egui())
    {
        return;
    }
    // With a tool selected the left button is the hand in the water (`use_tool`).
    let drag = (buttons.pressed(MouseButton::Left) && selection.0.is_none())
        || buttons.pressed(MouseButton::Right);
    for (mut t, mut o) in &mut cameras {
        let mut moved = false;
        if drag && motion.delta != Vec2::ZERO {
            o.yaw -= motion.delta.x * 0.006;
            o.pitch = (o.pitch + motion.delta.y * 0.006).clamp(-0.1, 1.5);
            moved = true;
        }
        if scroll.delta.y != 0.0 {
            o.distance = (o.distance * (1.0 - 0.1 * scroll.delta.y.clamp(-3.0, 3.0))).max(0.05);
            moved = true;
        }
        if moved {
            *t = o.transform();
        }
    }
}

/// The tool the left mouse button uses (`None`: it orbits the camera). T cycles it.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct ToolSelection(pub Option<ToolAction>);

impl ToolSelection {
    /// None → push → pull → stir → pour → drain → none.
    fn next(self) -> Self {
        Self(match self.0 {
            None => Some(ToolAction::Push),
            Some(ToolAction::Push) => Some(ToolAction::Pull),
            Some(ToolAction::Pull) => Some(ToolAction::Stir),
            Some(ToolAction::Stir) => Some(ToolAction::Pour),
            Some(ToolAction::Pour) => Some(ToolAction::Drain),
            Some(ToolAction::Drain) => None,
        })
    }
}

/// Set by the R key or the panel's Reset button: the scene is spawned anew (`reset`).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct ResetRequested(pub bool);

fn reset_requested(r: Res<ResetRequested>) -> bool {
    r.0
}

/// Spawns the active scene anew ([`crate::plugin::reset_scene`]).
fn reset(world: &mut World) {
    world.resource_mut::<ResetRequested>().0 = false;
    if let Err(e) = crate::plugin::reset_scene(world) {
        bevy::log::error!("reset: {e}");
    }
}

/// The scene files the panel offers (the `*.ron` beside the one `tidepool play` opened; the
/// asset root). Absent in the web build.
#[derive(Resource, Clone, Debug, Default)]
pub struct SceneFiles {
    /// The folder.
    pub dir: PathBuf,
    /// File names in it, sorted.
    pub names: Vec<String>,
    /// The one picked in the panel, to open next.
    pub picked: Option<String>,
}

impl SceneFiles {
    /// The `*.ron` files of `dir`, sorted (none if it cannot be read).
    pub fn scan(dir: PathBuf) -> Self {
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.ends_with(".ron"))
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        Self {
            dir,
            names,
            picked: None,
        }
    }
}

fn scene_picked(files: Option<Res<SceneFiles>>) -> bool {
    files.is_some_and(|f| f.picked.is_some())
}

/// Opens the picked scene file through the asset server (hot reload included): the old
/// scene root goes, the new one replaces the scene when it has loaded.
fn open_picked_scene(
    mut commands: Commands,
    mut files: ResMut<SceneFiles>,
    server: Res<AssetServer>,
    roots: Query<Entity, With<FluidSceneRoot>>,
) {
    let Some(name) = files.picked.take() else {
        return;
    };
    for e in &roots {
        commands.entity(e).despawn();
    }
    commands.spawn(FluidSceneRoot(server.load(name)));
}

/// T cycles the tool, R resets the scene.
fn pick_tool(
    input: Res<ButtonInput<KeyCode>>,
    mut selection: ResMut<ToolSelection>,
    mut reset: ResMut<ResetRequested>,
) {
    if input.just_pressed(KeyCode::KeyT) {
        *selection = selection.next();
    }
    if input.just_pressed(KeyCode::KeyR) {
        reset.0 = true;
    }
}

/// The selected tool acts where the cursor ray meets the water while the left button is
/// held (a [`FluidTool`] the plugin turns into a force field), and not at all otherwise.
fn use_tool(
    buttons: Res<ButtonInput<MouseButton>>,
    selection: Res<ToolSelection>,
    mut tool: ResMut<FluidTool>,
    mut contexts: EguiContexts,
    windows: Query<&Window>,
    cameras: Query<(&Camera, &GlobalTransform), With<OrbitCamera>>,
    fluids: Query<&FluidState>,
) {
    let over_ui = contexts
        .ctx_mut()
        .is_ok_and(|ctx| ctx.egui_wants_pointer_input() || ctx.is_pointer_over_egui());
    let mut held = false;
    if let Some(action) = selection.0
        && buttons.pressed(MouseButton::Left)
        && !over_ui
        && let (Some(window), Some((camera, at))) = (windows.iter().next(), cameras.iter().next())
        && let Some(cursor) = window.cursor_position()
        && let Ok(ray) = camera.viewport_to_world(at, cursor)
    {
        let reach = fluids.iter().next().map_or(0.02, |f| f.0.params().spacing);
        if let Some(hit) = water_hit(fluids.iter(), ray.origin, *ray.direction, reach) {
            tool.action = action;
            tool.point = hit;
            held = true;
        }
    }
    if tool.held != held {
        tool.held = held;
    }
}

/// B throws the panel's [`Throwable`] towards the water under the cursor (or the camera's
/// focus), from inside the container above that point, so the walls do not catch it.
fn throw_ball(
    mut commands: Commands,
    input: Res<ButtonInput<KeyCode>>,
    what: Res<Throwable>,
    windows: Query<&Window>,
    cameras: Query<(&Camera, &GlobalTransform, &OrbitCamera)>,
    containers: Query<&FluidContainer>,
    fluids: Query<&FluidState>,
) {
    if !input.just_pressed(KeyCode::KeyB) {
        return;
    }
    let (Some((camera, at, o)), Some(c)) = (cameras.iter().next(), containers.iter().next()) else {
        return;
    };
    let reach = fluids.iter().next().map_or(0.02, |f| f.0.params().spacing);
    let target = windows
        .iter()
        .next()
        .and_then(|w| w.cursor_position())
        .and_then(|cursor| camera.viewport_to_world(at, cursor).ok())
        .and_then(|ray| water_hit(fluids.iter(), ray.origin, *ray.direction, reach))
        .unwrap_or(o.focus);
    // From the camera's side of the target, inside the container's top.
    let back = (at.translation() - target).with_y(0.0).normalize_or_zero() * 0.15;
    let top = c.0.max.y - what.size;
    let from = (target + back).with_y(top).clamp(
        c.0.min + Vec3::splat(what.size),
        c.0.max - Vec3::splat(what.size),
    );
    throw(&mut commands, &what, from, target);
}

/// The export key's state: where, how many so far, what the last one wrote.
#[derive(Resource)]
struct Export {
    dir: PathBuf,
    requested: bool,
    count: u32,
    last: Option<String>,
    meshers: Vec<SurfaceMesher>,
    mesh: SurfaceMesh,
}

fn export_requested(export: Res<Export>) -> bool {
    export.requested
}

fn export(world: &mut World) {
    world.resource_scope(|world, mut export: Mut<Export>| {
        export.requested = false;
        let k = export.count;
        let dir = export.dir.clone();
        let obj = dir.join(format!("surface_{k:05}.obj"));
        let ply = dir.join(format!("particles_{k:05}.ply"));
        let export = &mut *export;
        let result = std::fs::create_dir_all(&dir).and_then(|_| {
            crate::headless::write_surface(world, &mut export.meshers, &mut export.mesh, &obj, &ply)
        });
        export.last = Some(match result {
            Ok(triangles) => {
                export.count += 1;
                format!(
                    "wrote {} ({triangles} triangles) and {}",
                    obj.display(),
                    ply.display()
                )
            }
            Err(e) => format!("export failed: {}: {e}", dir.display()),
        });
        if let Some(m) = &export.last {
            info!("{m}");
        }
    });
}

#[allow(clippy::too_many_arguments)]
fn panel(
    mut contexts: EguiContexts,
    mut settings: ResMut<ViewSettings>,
    mut clock: ResMut<FluidClock>,
    mut export: ResMut<Export>,
    report: Res<FluidReport>,
    slow: Res<SlowMotion>,
    mut selection: ResMut<ToolSelection>,
    mut tool: ResMut<FluidTool>,
    mut reset: ResMut<ResetRequested>,
    mut throwable: ResMut<Throwable>,
    mut files: Option<ResMut<SceneFiles>>,
    fluids: Query<&FluidState>,
    time: Res<Time<Real>>,
    mut fps: Local<f32>,
) -> Result {
    let dt = time.delta_secs();
    if dt > 0.0 {
        *fps = if *fps == 0.0 {
            1.0 / dt
        } else {
            0.95 * *fps + 0.05 / dt
        };
    }
    let ctx = contexts.ctx_mut()?;
    egui::Window::new("tidepool")
        .default_pos([12.0, 12.0])
        .resizable(false)
        .show(ctx, |ui| {
            if let Some(files) = files.as_mut()
                && !files.names.is_empty()
            {
                egui::CollapsingHeader::new("Scenes").show(ui, |ui| {
                    let mut picked = None;
                    for name in &files.names {
                        if ui.button(name.trim_end_matches(".ron")).clicked() {
                            picked = Some(name.clone());
                        }
                    }
                    if picked.is_some() {
                        files.picked = picked;
                    }
                });
                ui.separator();
            }
            let mut s = settings.clone();
            ui.label("Render (keys 1-4)");
            for mode in RenderMode::ALL {
                ui.radio_value(&mut s.mode, mode, mode.name());
            }
            ui.separator();
            ui.label("Colour (key C)");
            for c in ColourMode::ALL {
                ui.radio_value(&mut s.colour, c, c.name());
            }
            ui.add(egui::Slider::new(&mut s.speed_range, 0.1..=20.0).text("speed range m/s"));
            ui.add(
                egui::Slider::new(&mut s.density_error_range, 0.005..=0.5)
                    .text("density error range"),
            );
            ui.add(
                egui::Slider::new(&mut s.pressure_range, 100.0..=100_000.0)
                    .logarithmic(true)
                    .text("pressure range Pa"),
            );
            ui.separator();
            ui.label("Surface");
            ui.add(egui::Slider::new(&mut s.surface_cell, 0.25..=1.0).text("cell / h"));
            ui.add(egui::Slider::new(&mut s.smoothing, 0..=10).text("smoothing"));
            ui.add(egui::Slider::new(&mut s.splat_scale, 0.3..=1.5).text("splat radius / s"));
            if s != *settings {
                *settings = s;
            }
            ui.separator();
            let particles: usize = fluids.iter().map(|f| f.0.len()).sum();
            ui.label(format!(
                "t = {:.2} s   {particles} particles (poured {}, drained {})   {:.0} fps",
                report.time, report.emitted, report.drained, *fps
            ));
            // The trade at a glance: solver and knobs beside what they buy and cost.
            let knobs = fluids
                .iter()
                .next()
                .map(|f| {
                    let p = f.0.params();
                    p.method.knobs(p.gas_constant)
                })
                .unwrap_or_default();
            ui.label(format!(
                "solver {} ({knobs})   density error {:.2} % (max {:.1} %)   real time x{:.2}",
                report.solver,
                report.density_error_mean_pct,
                report.density_error_max_pct,
                report.real_time_factor
            ));
            ui.label(format!(
                "dt {:.2} ms x {} per tick ({})",
                report.dt * 1e3,
                report.substeps,
                report.dt_limit
            ));
            if report.iterations_last > 0 {
                ui.label(format!(
                    "pressure solve: {} iterations in the last tick ({:.1} per step)",
                    report.iterations_last,
                    report.iterations_last as f64 / report.substeps.max(1) as f64
                ));
            }
            if slow.speed < 0.98 && !clock.paused {
                // The machine cannot step this scene in real time: say so.
                ui.colored_label(
                    egui::Color32::from_rgb(240, 200, 60),
                    format!(
                        "slow motion x{:.2}: this machine steps the scene at {:.2} x real time",
                        slow.speed, report.real_time_factor
                    ),
                );
            }
            for w in report.warnings.iter().take(3) {
                ui.colored_label(egui::Color32::from_rgb(230, 120, 60), w);
            }
            ui.horizontal(|ui| {
                let label = if clock.paused {
                    "Run (Space)"
                } else {
                    "Pause (Space)"
                };
                if ui.button(label).clicked() {
                    clock.paused = !clock.paused;
                }
                if ui
                    .add_enabled(clock.paused, egui::Button::new("Step (.)"))
                    .clicked()
                {
                    clock.step_once = true;
                }
                if ui.button("Reset (R)").clicked() {
                    reset.0 = true;
                }
                if ui.button("Export OBJ + PLY (E)").clicked() {
                    export.requested = true;
                }
            });
            ui.horizontal(|ui| {
                ui.label("tool (T):");
                for (label, choice) in [
                    ("orbit", None),
                    ("push", Some(ToolAction::Push)),
                    ("pull", Some(ToolAction::Pull)),
                    ("stir", Some(ToolAction::Stir)),
                    ("pour", Some(ToolAction::Pour)),
                    ("drain", Some(ToolAction::Drain)),
                ] {
                    ui.radio_value(&mut selection.0, choice, label);
                }
            });
            ui.horizontal(|ui| {
                ui.label("throw (B):");
                for (label, shape) in [
                    ("ball", ThrowShape::Ball),
                    ("box", ThrowShape::Box),
                    ("capsule", ThrowShape::Capsule),
                ] {
                    ui.radio_value(&mut throwable.shape, shape, label);
                }
                if ui.button("light").clicked() {
                    throwable.density = Throwable::LIGHT;
                }
                if ui.button("heavy").clicked() {
                    throwable.density = Throwable::HEAVY;
                }
            });
            ui.add(egui::Slider::new(&mut throwable.size, 0.02..=0.3).text("size m"));
            ui.add(egui::Slider::new(&mut throwable.density, 50.0..=8000.0).text("density kg/m³"));
            ui.add(egui::Slider::new(&mut throwable.speed, 0.0..=20.0).text("speed m/s"));
            if selection.0.is_some() {
                ui.add(egui::Slider::new(&mut tool.radius, 0.02..=0.5).text("tool radius m"));
                ui.add(
                    egui::Slider::new(&mut tool.strength, 1.0..=400.0).text("tool strength m/s²"),
                );
            }
            if let Some(m) = &export.last {
                ui.label(m);
            }
            ui.small(
                "B throws at the cursor, F frames the tank, Space pauses, . steps, R resets, \
                 T picks a tool (left drag uses it), right drag orbits, wheel zooms",
            );
        });
    Ok(())
}
