//! The game around the render layer: an orbit camera that frames each new container, keys,
//! an egui panel (render and colour modes, ranges, surface settings, stats), pause, throwing
//! balls, and exporting the surface (OBJ) and particles (PLY, CSV).
//!
//! Keys: 1-4 render modes, C colour modes, Space pause, . one step while paused, R reset, T tool
//! (orbit, push, pull, stir, pour, drain: left drag in the water uses it), E export, B throw a ball, F frame
//! the container; drag with the right mouse button (or the left one without a tool) to orbit,
//! wheel to zoom.

use super::{
    ColourMode, FluidViewPlugin, RenderMode, StagePlugin, ViewSettings, scene_camera, tonemapping,
};
use crate::plugin::tools::{FluidTool, Grab, ThrowShape, Throwable, ToolAction, throw, water_hit};
use crate::plugin::{
    ActiveScene, BudgetSource, FluidClock, FluidContainer, FluidReport, FluidSceneRoot,
    FluidSensor, FluidSettings, FluidState, ParticleBudget, SlowMotion,
};
use crate::surface::{SurfaceMesh, SurfaceMesher};
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy::render::view::NoIndirectDrawing;
use bevy_egui::{
    EguiContext, EguiContexts, EguiPlugin, EguiPreUpdateSet, EguiPrimaryContextPass, egui,
};
use bevy_rapier3d::prelude::{QueryFilter, ReadRapierContext, RigidBody};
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
            .init_resource::<Grab>()
            .init_resource::<ToolSelection>()
            .init_resource::<ResetRequested>()
            .init_resource::<BudgetOnReset>()
            .init_resource::<Throwable>()
            .init_resource::<Screenshots>()
            .init_resource::<History>()
            .insert_resource(HelpShown(false))
            .add_systems(Startup, spawn_camera)
            // Before the context's first pass, so that no pass lays text out without a font.
            .add_systems(
                PreUpdate,
                panel_fonts
                    .after(EguiPreUpdateSet::InitContexts)
                    .before(EguiPreUpdateSet::BeginPass),
            )
            .add_systems(
                Update,
                (
                    keys,
                    window_keys,
                    pick_tool,
                    orbit,
                    use_tool,
                    frame_new_containers,
                    throw_ball,
                    export.run_if(export_requested),
                    reset.run_if(reset_requested),
                    open_picked_scene.run_if(scene_picked),
                    open_typed_file.run_if(open_requested),
                )
                    .chain(),
            )
            .add_systems(
                EguiPrimaryContextPass,
                (panel, solver_panel, help_overlay, frame_beside_panel).chain(),
            );
        #[cfg(target_arch = "wasm32")]
        app.add_systems(Last, super::web::page_status);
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

/// The name the panel's font is registered under.
const PANEL_FONT: &str = "Ubuntu-Light";

/// The panel's fonts: egui's Ubuntu Light alone, for both families (egui's `default_fonts` adds
/// Hack and two emoji fonts that no label uses).
fn panel_font_definitions() -> egui::FontDefinitions {
    let mut fonts = egui::FontDefinitions::empty();
    fonts.font_data.insert(
        PANEL_FONT.to_owned(),
        std::sync::Arc::new(egui::FontData::from_static(
            epaint_default_fonts::UBUNTU_LIGHT,
        )),
    );
    for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
        fonts.families.insert(family, vec![PANEL_FONT.to_owned()]);
    }
    fonts
}

/// Gives each new egui context the panel's fonts.
fn panel_fonts(mut contexts: Query<&mut EguiContext, Added<EguiContext>>) {
    for mut context in &mut contexts {
        context.get_mut().set_fonts(panel_font_definitions());
    }
}

fn spawn_camera(mut commands: Commands) {
    let t = Transform::from_xyz(0.4, 0.8, 2.0).looking_at(Vec3::new(0.0, 0.2, 0.0), Vec3::Y);
    commands.spawn((
        Camera3d::default(),
        tonemapping(),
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

/// Frames the view in the part of the window that the panel (the "tidepool" window at the
/// left) leaves free: the camera's image is the left part of the image of a window wider by
/// the panel's width ([`bevy::camera::SubCameraView`]), so the point the camera looks at sits
/// in the middle of the free part, at the scale the full window would show it.
/// A panel that is collapsed, moved away from the left edge or wider than half the window
/// leaves the full view.
fn frame_beside_panel(
    mut contexts: EguiContexts,
    windows: Query<&Window, With<bevy::window::PrimaryWindow>>,
    mut cameras: Query<&mut Camera, With<OrbitCamera>>,
) -> Result {
    let Ok(window) = windows.single() else {
        return Ok(());
    };
    let ctx = contexts.ctx_mut()?;
    let rect = ctx.data(|d| d.get_temp::<Option<egui::Rect>>(panel_rect_id()).flatten());
    let (w, h) = (window.physical_width(), window.physical_height());
    let panel = rect
        .filter(|r| r.left() < 0.1 * r.width() + 40.0 && r.height() > 80.0)
        .map(|r| (r.right() * window.scale_factor()).round() as u32)
        .filter(|&p| p > 0 && p < w / 2);
    let view = panel.map(|p| bevy::camera::SubCameraView {
        full_size: UVec2::new(w + p, h),
        offset: Vec2::ZERO,
        size: UVec2::new(w, h),
    });
    for mut camera in &mut cameras {
        if camera.sub_camera_view != view {
            camera.sub_camera_view = view;
        }
    }
    Ok(())
}

/// What the camera orbits: the scene camera's target, or the container's centre.
fn look_at(scene: Option<&crate::scene::Scene>, c: &crate::sph::BoxContainer) -> Vec3 {
    scene
        .and_then(|s| s.camera.as_ref())
        .map(|c| Vec3::from_array(c.look_at))
        .unwrap_or(0.5 * (c.min + c.max))
}

/// Every key and mouse binding of the sandbox, as the help overlay (H) and `tidepool play
/// --help` list them.
pub const KEYS: &[(&str, &str)] = &[
    ("H or F1", "this help"),
    (
        "left drag",
        "use the tool (push, pull, stir, pour, drain, grab), or orbit with none",
    ),
    ("right drag", "orbit the camera"),
    ("middle drag", "pan"),
    ("wheel", "zoom"),
    ("T", "next tool: orbit, push, pull, stir, pour, drain, grab"),
    (
        "B",
        "throw the panel's object at the water under the cursor",
    ),
    ("Space", "pause / run (fluid and bodies)"),
    (".", "one tick while paused"),
    ("R", "reset the scene"),
    ("F", "frame the container (reset the camera)"),
    (
        "1 2 3 4",
        "render: particles, splats, surface, surface particles",
    ),
    ("C", "colour: water, speed, density error, pressure"),
    (
        "E",
        "export the surface (OBJ) and the particles (PLY, CSV) to exports/ (downloads on the web)",
    ),
    ("P", "screenshot of the window to screenshots/"),
    ("F11", "fullscreen"),
];

/// Whether the help overlay is shown (H or F1).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct HelpShown(pub bool);

/// Screenshots taken with P so far.
#[derive(Resource, Clone, Copy, Debug, Default)]
struct Screenshots(u32);

/// H / F1 toggle the help, P saves a screenshot, F11 toggles fullscreen.
fn window_keys(
    mut commands: Commands,
    input: Res<ButtonInput<KeyCode>>,
    mut help: ResMut<HelpShown>,
    mut shots: ResMut<Screenshots>,
    mut windows: Query<&mut Window>,
) {
    if input.just_pressed(KeyCode::KeyH) || input.just_pressed(KeyCode::F1) {
        help.0 = !help.0;
    }
    if input.just_pressed(KeyCode::KeyP) {
        use bevy::render::view::screenshot::{Screenshot, save_to_disk};
        let path = PathBuf::from(format!("screenshots/screenshot_{:03}.png", shots.0));
        // In the browser Bevy offers the picture as a download (no folder to make).
        let made = if cfg!(target_arch = "wasm32") {
            Ok(())
        } else {
            std::fs::create_dir_all("screenshots")
        };
        if let Err(e) = made {
            bevy::log::error!("screenshot: screenshots/: {e}");
        } else {
            info!("screenshot: {}", path.display());
            commands
                .spawn(Screenshot::primary_window())
                .observe(save_to_disk(path));
            shots.0 += 1;
        }
    }
    if input.just_pressed(KeyCode::F11) {
        use bevy::window::{MonitorSelection, WindowMode};
        for mut w in &mut windows {
            w.mode = match w.mode {
                WindowMode::Windowed => WindowMode::BorderlessFullscreen(MonitorSelection::Current),
                _ => WindowMode::Windowed,
            };
        }
    }
}

/// The last seconds of step time and density error, for the panel's plot.
#[derive(Resource, Clone, Debug, Default)]
struct History {
    /// (ms of SPH stages in the frame's tick, mean density error %), oldest first.
    samples: std::collections::VecDeque<(f32, f32)>,
}

/// How many frames the plot keeps (about 10 s at 60 fps).
const HISTORY_LEN: usize = 600;

/// A labelled row of buttons choosing one of `options` for `value`.
fn choice_row<T: PartialEq + Copy, const N: usize>(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut T,
    options: [(&str, T); N],
) {
    ui.horizontal(|ui| {
        ui.label(label);
        for (text, option) in options {
            ui.selectable_value(value, option, text);
        }
    });
}

/// The "Solver" window: the method and every parameter of the first fluid, edited live
/// through its [`FluidSettings`] (a refused edit keeps the running parameters and is logged),
/// model toggles, and a plot of step time and density error over the last seconds.
fn solver_panel(
    mut contexts: EguiContexts,
    report: Res<FluidReport>,
    mut history: ResMut<History>,
    mut fluids: Query<(&Name, &mut FluidSettings, &FluidState)>,
    mut respace: ResMut<BudgetOnReset>,
    budget: Option<Res<ParticleBudget>>,
    mut reset: ResMut<ResetRequested>,
) -> Result {
    let t = &report.last_tick;
    let step_ms = (t.neighbours + t.density + t.forces + t.pressure + t.integrate) as f32;
    if history.samples.len() == HISTORY_LEN {
        history.samples.pop_front();
    }
    history
        .samples
        .push_back((step_ms, report.density_error_mean_pct as f32));
    let ctx = contexts.ctx_mut()?;
    let right = ctx.content_rect().right();
    egui::Window::new("Solver")
        .default_pos([right - 340.0, 12.0])
        .default_open(false)
        .resizable(false)
        .show(ctx, |ui| {
            plot(ui, &history.samples);
            let count = fluids.iter().count();
            let Some((name, mut settings, state)) = fluids.iter_mut().next() else {
                ui.label("no fluid");
                return;
            };
            ui.label(format!("fluid \"{name}\" (1 of {count})"));
            let mut p = settings.0.clone();
            budget_row(
                ui,
                state.0.len(),
                budget.as_deref(),
                &mut respace,
                &mut reset,
            );
            if let Some(e) = &respace.error {
                ui.colored_label(egui::Color32::from_rgb(230, 120, 60), e);
            }
            ui.horizontal(|ui| {
                use crate::sph::{DfsphParams, PbfParams, PressureMethod, TaitParams};
                for (label, m) in [
                    ("Müller 2003", PressureMethod::Muller2003),
                    ("Tait", PressureMethod::Tait(TaitParams::default())),
                    ("DFSPH", PressureMethod::Dfsph(DfsphParams::default())),
                    ("PBF", PressureMethod::Pbf(PbfParams::default())),
                ] {
                    let on = p.method.name() == m.name();
                    if ui.selectable_label(on, label).clicked() && !on {
                        p.method = m;
                    }
                }
            });
            match &mut p.method {
                crate::sph::PressureMethod::Muller2003 => {
                    ui.add(
                        egui::Slider::new(&mut p.gas_constant, 10.0..=10_000.0)
                            .logarithmic(true)
                            .text("k m²/s²"),
                    );
                }
                crate::sph::PressureMethod::Tait(t) => {
                    ui.add(egui::Slider::new(&mut t.speed_of_sound, 5.0..=100.0).text("c m/s"));
                }
                crate::sph::PressureMethod::Dfsph(d) => {
                    ui.add(
                        egui::Slider::new(&mut d.density_tolerance_pct, 0.01..=0.5)
                            .logarithmic(true)
                            .text("density tolerance %"),
                    );
                    ui.add(
                        egui::Slider::new(&mut d.divergence_tolerance_pct, 0.01..=0.5)
                            .logarithmic(true)
                            .text("divergence tolerance %"),
                    );
                    use crate::sph::DfsphGradient;
                    choice_row(
                        ui,
                        "pair gradient",
                        &mut d.gradient,
                        [
                            ("poly6 (calm, fewer iterations)", DfsphGradient::Poly6),
                            ("spiky (Müller 2003)", DfsphGradient::Spiky),
                        ],
                    );
                }
                crate::sph::PressureMethod::Pbf(b) => {
                    ui.add(egui::Slider::new(&mut b.iterations, 1..=16).text("iterations"));
                }
            }
            ui.add(egui::Slider::new(&mut p.viscosity, 0.0..=20.0).text("μ Pa·s"));
            ui.add(egui::Slider::new(&mut p.surface_tension, 0.0..=5.0).text("σ N/m"));
            use crate::sph::TensionModel;
            choice_row(
                ui,
                "tension",
                &mut p.tension_model,
                [
                    ("Müller 2003 (colour field)", TensionModel::Muller2003),
                    ("Akinci 2013 (pairs)", TensionModel::Akinci2013),
                ],
            );
            ui.add(egui::Slider::new(&mut p.surface_threshold, 0.1..=50.0).text("l 1/m"));
            let s = p.spacing;
            ui.add(egui::Slider::new(&mut p.smoothing_radius, 1.2 * s..=4.0 * s).text("h m"));
            ui.add(egui::Slider::new(&mut p.rest_density, 500.0..=2000.0).text("ρ0 kg/m³"));
            ui.add(
                egui::Slider::new(&mut p.dt, 1e-4..=0.02)
                    .logarithmic(true)
                    .text("dt s (largest with CFL)"),
            );
            let mut adaptive = p.cfl.is_some();
            ui.horizontal(|ui| {
                ui.checkbox(&mut adaptive, "adaptive (CFL)");
                let mut c = p.cfl.unwrap_or(0.4);
                if adaptive {
                    ui.add(egui::Slider::new(&mut c, 0.05..=1.0).text("C"));
                }
                p.cfl = adaptive.then_some(c);
            });
            ui.horizontal(|ui| {
                let m = &mut p.models;
                ui.checkbox(&mut m.pressure, "pressure");
                ui.checkbox(&mut m.viscosity, "viscosity");
                ui.checkbox(&mut m.surface_tension, "surface tension");
                ui.checkbox(&mut m.gravity, "gravity");
            });
            if p != settings.0 {
                settings.0 = p;
            }
        });
    Ok(())
}

/// Step time (ms, orange) and mean density error (%, blue) over the kept frames, each scaled
/// to its own maximum, which the labels give.
fn plot(ui: &mut egui::Ui, samples: &std::collections::VecDeque<(f32, f32)>) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(300.0, 70.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, egui::Color32::from_gray(24));
    let max_ms = samples.iter().map(|s| s.0).fold(1e-3, f32::max);
    let max_err = samples.iter().map(|s| s.1).fold(1e-3, f32::max);
    let n = samples.len().max(2) as f32 - 1.0;
    for (pick, max, colour) in [
        (0, max_ms, egui::Color32::from_rgb(240, 160, 60)),
        (1, max_err, egui::Color32::from_rgb(90, 160, 240)),
    ] {
        let points: Vec<egui::Pos2> = samples
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let v = if pick == 0 { s.0 } else { s.1 };
                egui::pos2(
                    rect.left() + rect.width() * k as f32 / n,
                    rect.bottom() - rect.height() * (v / max).clamp(0.0, 1.0),
                )
            })
            .collect();
        painter.add(egui::Shape::line(points, egui::Stroke::new(1.5, colour)));
    }
    let last = samples.back().copied().unwrap_or_default();
    ui.horizontal(|ui| {
        ui.colored_label(
            egui::Color32::from_rgb(240, 160, 60),
            format!("step {:.1} ms (max {max_ms:.1})", last.0),
        );
        ui.colored_label(
            egui::Color32::from_rgb(90, 160, 240),
            format!("density error {:.2} % (max {max_err:.2})", last.1),
        );
    });
}

/// The help overlay: every binding of [`KEYS`]; while it is closed, a one-line hint at the
/// bottom of the window (the scene stays in view at first start).
fn help_overlay(mut contexts: EguiContexts, mut help: ResMut<HelpShown>) -> Result {
    let ctx = contexts.ctx_mut()?;
    if !help.0 {
        egui::Area::new(egui::Id::new("keys hint"))
            .anchor(egui::Align2::CENTER_BOTTOM, [0.0, -8.0])
            .interactable(false)
            .show(ctx, |ui| {
                ui.label(
                    egui::RichText::new(
                        "H: every key · right drag: orbit · wheel: zoom · B: throw · T: next tool · R: reset",
                    )
                    .color(egui::Color32::from_gray(220)),
                );
            });
        return Ok(());
    }
    let mut open = true;
    egui::Window::new("Keys (H)")
        .open(&mut open)
        .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
        .resizable(false)
        .show(ctx, |ui| {
            egui::Grid::new("keys").striped(true).show(ui, |ui| {
                for (key, what) in KEYS {
                    ui.strong(*key);
                    ui.label(*what);
                    ui.end_row();
                }
            });
        });
    if !open {
        help.0 = false;
    }
    Ok(())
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
        if buttons.pressed(MouseButton::Middle) && motion.delta != Vec2::ZERO {
            // Pan: move the focus in the view plane, at a rate that keeps the point under the
            // cursor roughly under it.
            let (right, up) = (t.right(), t.up());
            let k = o.distance * 0.0015;
            o.focus += (-right * motion.delta.x + up * motion.delta.y) * k;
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
    /// None → push → pull → stir → pour → drain → grab → none.
    fn next(self) -> Self {
        Self(match self.0 {
            None => Some(ToolAction::Push),
            Some(ToolAction::Push) => Some(ToolAction::Pull),
            Some(ToolAction::Pull) => Some(ToolAction::Stir),
            Some(ToolAction::Stir) => Some(ToolAction::Pour),
            Some(ToolAction::Pour) => Some(ToolAction::Drain),
            Some(ToolAction::Drain) => Some(ToolAction::Grab),
            Some(ToolAction::Grab) => None,
        })
    }
}

/// Set by the R key or the panel's Reset button: the scene is spawned anew (`reset`).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct ResetRequested(pub bool);

fn reset_requested(r: Res<ResetRequested>) -> bool {
    r.0
}

/// A particle count the Solver panel set, for the next reset (the lattice is made when a
/// scene spawns).
#[derive(Resource, Clone, Debug, Default)]
struct BudgetOnReset {
    /// The count the slider holds (`None`: the running one).
    particles: Option<u64>,
    /// The slider is at the calibrated count (a reset then records the budget as `auto`).
    auto: bool,
    /// Why the last reset at a new count did not spawn.
    error: Option<String>,
}

/// The panel's budget row: the particles now and where their count came from, a slider for
/// the count at the next reset (logarithmic, 1 000 to 2 000 000), the calibrated count as a
/// button when the machine was timed, and the reset that applies it.
fn budget_row(
    ui: &mut egui::Ui,
    now: usize,
    budget: Option<&ParticleBudget>,
    respace: &mut BudgetOnReset,
    reset: &mut ResetRequested,
) {
    let source = budget.map_or(BudgetSource::Scene, |b| b.source);
    let calibrated = budget.and_then(|b| b.calibration.clone());
    let why = match source {
        BudgetSource::Scene => "the scene's spacing".to_string(),
        BudgetSource::Count => "a count asked for".to_string(),
        BudgetSource::Auto => "auto: this machine at 1.2x real time".to_string(),
    };
    ui.label(format!("{now} particles ({why})"));
    if let Some((_, _, Some(limit))) = budget.and_then(|b| b.last.as_ref()) {
        ui.colored_label(egui::Color32::from_rgb(230, 170, 60), limit.to_string());
    }
    ui.horizontal(|ui| {
        let mut want = respace.particles.unwrap_or(now as u64).max(1) as f64;
        let slider = egui::Slider::new(&mut want, 1_000.0..=2_000_000.0)
            .logarithmic(true)
            .integer()
            .text("particles");
        if ui.add(slider).changed() {
            respace.particles = Some(want.round() as u64);
            respace.auto = false;
        }
        if let Some((n, account)) = &calibrated
            && ui
                .selectable_label(respace.auto, format!("Auto ({n})"))
                .on_hover_text(account)
                .clicked()
        {
            respace.particles = Some(*n);
            respace.auto = true;
        }
    });
    if let Some(n) = respace.particles
        && ui.button(format!("reset at ~{n} particles")).clicked()
    {
        reset.0 = true;
    }
}

/// Spawns the active scene anew ([`crate::plugin::reset_scene`]); with a new count from the
/// panel, at that budget ([`ParticleBudget`]).
fn reset(world: &mut World) {
    world.resource_mut::<ResetRequested>().0 = false;
    let pending = std::mem::take(&mut *world.resource_mut::<BudgetOnReset>());
    if let Some(n) = pending.particles {
        let mut budget = world.get_resource_or_insert_with(ParticleBudget::default);
        budget.particles = Some(n);
        budget.source = if pending.auto {
            BudgetSource::Auto
        } else {
            BudgetSource::Count
        };
    }
    let error = crate::plugin::reset_scene(world).err().map(|e| {
        bevy::log::error!("reset: {e}");
        e.to_string()
    });
    world.resource_mut::<BudgetOnReset>().error = error;
}

/// The scene files the panel offers: the `*.ron` beside the one `tidepool play` opened (the
/// asset root), or in the web build the bundled play scenes ([`crate::scene::bundled`]).
#[derive(Resource, Clone, Debug, Default)]
pub struct SceneFiles {
    /// The folder (empty for the bundled scenes).
    pub dir: PathBuf,
    /// The names are [`crate::scene::bundled::SCENES`]: picking one spawns its text (no files,
    /// no hot reload, no "open file").
    pub bundled: bool,
    /// File names in it, sorted.
    pub names: Vec<String>,
    /// The one picked in the panel, to open next.
    pub picked: Option<String>,
    /// The path typed into the panel's "open file" field.
    pub open_path: String,
    /// Set by the panel's Open button: load `open_path` next.
    pub open_requested: bool,
    /// Why the last Open failed (the file's first error, with line and field).
    pub open_error: Option<String>,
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
            ..Default::default()
        }
    }

    /// The bundled play scenes (the web build's picker).
    pub fn bundled() -> Self {
        Self {
            names: crate::scene::bundled::SCENES
                .iter()
                .map(|(file, _)| file.to_string())
                .collect(),
            bundled: true,
            ..Default::default()
        }
    }
}

/// Despawns the scene roots (what the asset server spawned from a file).
fn despawn_scene_roots(world: &mut World) {
    let roots: Vec<Entity> = world
        .query_filtered::<Entity, With<FluidSceneRoot>>()
        .iter(world)
        .collect();
    for e in roots {
        world.despawn(e);
    }
}

/// Despawns the running scene and spawns `scene` in its place.
fn replace_scene(world: &mut World, scene: &crate::scene::Scene) -> Result<(), String> {
    despawn_scene_roots(world);
    crate::plugin::spawn_scene(world, scene).map_err(|e| e.to_string())
}

fn scene_picked(files: Option<Res<SceneFiles>>) -> bool {
    files.is_some_and(|f| f.picked.is_some())
}

fn open_requested(files: Option<Res<SceneFiles>>) -> bool {
    files.is_some_and(|f| f.open_requested)
}

/// Opens the file typed into the panel (any path, not only the asset folder): loaded and
/// checked here, spawned in place of the running scene; a file with errors keeps the running
/// scene and the panel shows the first error (file:line:column, field). No hot reload for it.
fn open_typed_file(world: &mut World) {
    let path = {
        let mut files = world.resource_mut::<SceneFiles>();
        files.open_requested = false;
        PathBuf::from(files.open_path.trim())
    };
    let result = crate::scene::load_file(&path, &[])
        .map_err(|e| e.to_string())
        .and_then(|scene| replace_scene(world, &scene));
    let error = result.err();
    if let Some(e) = &error {
        bevy::log::error!("open {}: {e}", path.display());
    }
    world.resource_mut::<SceneFiles>().open_error = error;
}

/// Opens the picked scene: a file through the asset server (hot reload included; the old
/// scene root goes, the new one replaces the scene when it has loaded), a bundled scene from
/// its text at once.
fn open_picked_scene(world: &mut World) {
    let (name, bundled) = {
        let mut files = world.resource_mut::<SceneFiles>();
        let Some(name) = files.picked.take() else {
            return;
        };
        (name, files.bundled)
    };
    if bundled {
        let result = match crate::scene::bundled::text(&name) {
            Some(text) => crate::scene::load_str(text, &name, &[])
                .map_err(|e| e.to_string())
                .and_then(|scene| replace_scene(world, &scene)),
            None => Err(format!("no bundled scene {name}")),
        };
        if let Err(e) = &result {
            bevy::log::error!("open {name}: {e}");
        }
        world.resource_mut::<SceneFiles>().open_error = result.err();
        return;
    }
    despawn_scene_roots(world);
    let handle = world.resource::<AssetServer>().load(name);
    world.spawn(FluidSceneRoot(handle));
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
    cursor: CursorRay,
    fluids: Query<&FluidState>,
    mut hand: GrabHand,
) {
    if !buttons.pressed(MouseButton::Left) && hand.grab.body.is_some() {
        hand.grab.body = None;
    }
    let over_ui = contexts
        .ctx_mut()
        .is_ok_and(|ctx| ctx.egui_wants_pointer_input() || ctx.is_pointer_over_egui());
    let mut held = false;
    if let Some(action) = selection.0
        && buttons.pressed(MouseButton::Left)
        && !over_ui
        && let Some(ray) = cursor.ray()
    {
        if action == ToolAction::Grab {
            hand.follow(ray, buttons.just_pressed(MouseButton::Left));
            return;
        }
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

/// The window's cursor and the orbit camera: the ray under the cursor.
#[derive(bevy::ecs::system::SystemParam)]
struct CursorRay<'w, 's> {
    windows: Query<'w, 's, &'static Window>,
    cameras: Query<'w, 's, (&'static Camera, &'static GlobalTransform), With<OrbitCamera>>,
}

impl CursorRay<'_, '_> {
    /// The world ray through the cursor, if it is over the window.
    fn ray(&self) -> Option<Ray3d> {
        let (window, (camera, at)) = (self.windows.iter().next()?, self.cameras.iter().next()?);
        camera.viewport_to_world(at, window.cursor_position()?).ok()
    }
}

/// What the grab tool needs of the world: the held body, the depth along the ray at which it
/// was picked, rapier's ray cast and the bodies' poses.
#[derive(bevy::ecs::system::SystemParam)]
struct GrabHand<'w, 's> {
    grab: ResMut<'w, Grab>,
    depth: Local<'s, f32>,
    rapier: ReadRapierContext<'w, 's>,
    poses: Query<'w, 's, &'static Transform, With<RigidBody>>,
}

impl GrabHand<'_, '_> {
    /// The grab tool under the cursor ray: on the press, the dynamic body the ray hits is
    /// held at the hit point (its depth along the ray kept); while the button is held the
    /// spring's target follows the cursor at that depth.
    fn follow(&mut self, ray: Ray3d, pressed_now: bool) {
        if pressed_now {
            let hit = self.rapier.single().ok().and_then(|ctx| {
                ctx.cast_ray(
                    ray.origin,
                    *ray.direction,
                    100.0,
                    true,
                    QueryFilter::only_dynamic(),
                )
            });
            if let Some((e, toi)) = hit
                && let Ok(t) = self.poses.get(e)
            {
                let point = ray.origin + *ray.direction * toi;
                *self.depth = toi;
                let anchor = t.compute_affine().inverse().transform_point3(point);
                *self.grab = Grab {
                    body: Some(e),
                    anchor,
                    target: point,
                    ..*self.grab
                };
            }
        } else if self.grab.body.is_some() {
            self.grab.target = ray.origin + *ray.direction * *self.depth;
        }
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

/// E: the surface of every fluid as OBJ, its particles as PLY and as CSV (the columns of
/// `tidepool run`'s frames), numbered; files in the export folder, downloads in the browser.
fn export(world: &mut World) {
    world.resource_scope(|world, mut export: Mut<Export>| {
        export.requested = false;
        let k = export.count;
        let names = [
            format!("surface_{k:05}.obj"),
            format!("particles_{k:05}.ply"),
            format!("particles_{k:05}.csv"),
        ];
        let export = &mut *export;
        let (mut obj, mut ply, mut csv) = (Vec::new(), Vec::new(), Vec::new());
        let made = crate::headless::write_surface_to(
            world,
            &mut export.meshers,
            &mut export.mesh,
            &mut obj,
            &mut ply,
        )
        .and_then(|t| crate::headless::write_particles_to(world, &mut csv).map(|_| t));
        let files = [(&names[0], obj), (&names[1], ply), (&names[2], csv)];
        let result = match made {
            Ok(triangles) => save(&export.dir, files).map(|_| triangles),
            Err(e) => Err(e.to_string()),
        };
        export.last = Some(match result {
            Ok(triangles) => {
                export.count += 1;
                format!(
                    "exported {} ({triangles} triangles), {} and {}{}",
                    names[0],
                    names[1],
                    names[2],
                    if cfg!(target_arch = "wasm32") {
                        " (downloads)".to_string()
                    } else {
                        format!(" to {}", export.dir.display())
                    }
                )
            }
            Err(e) => format!("export failed: {e}"),
        });
        if let Some(m) = &export.last {
            info!("{m}");
        }
    });
}

/// Writes an export's files into `dir`.
#[cfg(not(target_arch = "wasm32"))]
fn save(dir: &std::path::Path, files: [(&String, Vec<u8>); 3]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for (name, bytes) in files {
        let path = dir.join(name);
        std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// Offers an export's files to the browser as downloads (a page has no folder to write).
#[cfg(target_arch = "wasm32")]
fn save(_dir: &std::path::Path, files: [(&String, Vec<u8>); 3]) -> Result<(), String> {
    super::web::forget_downloads();
    for (name, bytes) in files {
        let mime = if name.ends_with(".csv") {
            "text/csv"
        } else {
            "application/octet-stream"
        };
        super::web::download(name, &bytes, mime)?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn panel(
    mut contexts: EguiContexts,
    mut settings: ResMut<ViewSettings>,
    mut clock: ResMut<FluidClock>,
    mut export: ResMut<Export>,
    (report, budget): (Res<FluidReport>, Option<Res<ParticleBudget>>),
    slow: Res<SlowMotion>,
    mut selection: ResMut<ToolSelection>,
    mut tool: ResMut<FluidTool>,
    mut reset: ResMut<ResetRequested>,
    mut throwable: ResMut<Throwable>,
    mut files: Option<ResMut<SceneFiles>>,
    fluids: Query<&FluidState>,
    sensors: Query<(&Name, &FluidSensor)>,
    time: Res<Time<Real>>,
    adapter: Option<Res<bevy::render::renderer::RenderAdapterInfo>>,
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
    let shown = egui::Window::new("tidepool")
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
                    // A browser page has no files to open.
                    if !files.bundled {
                        ui.horizontal(|ui| {
                            ui.add(
                                egui::TextEdit::singleline(&mut files.open_path)
                                    .hint_text("path/to/scene.ron")
                                    .desired_width(200.0),
                            );
                            if ui.button("Open file").clicked()
                                && !files.open_path.trim().is_empty()
                            {
                                files.open_requested = true;
                            }
                        });
                    }
                    if let Some(e) = &files.open_error {
                        ui.colored_label(egui::Color32::from_rgb(230, 120, 60), e);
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
            // The budget that laid the water (the Solver window changes it).
            ui.label(match budget.as_deref() {
                Some(ParticleBudget {
                    particles: Some(n),
                    source,
                    ..
                }) => format!("budget: {n} particles ({}; Solver window to change)", source.name()),
                _ => "budget: the scene's spacing (Solver window to change)".to_string(),
            });
            // Particle sensors (a bucket's counter, a drain of any shape): the water inside
            // as a count and a volume (a particle holds mass / ρ0).
            let litres = fluids.iter().next().map_or(0.0, |f| {
                1e3 * f.0.particle_mass() / f.0.params().rest_density
            });
            for (name, sensor) in &sensors {
                ui.label(if sensor.remove {
                    format!("drain {name}: {} particles removed", sensor.removed)
                } else {
                    format!(
                        "sensor {name}: {} particles inside ({:.2} L)",
                        sensor.inside,
                        sensor.inside as f32 * litres
                    )
                });
            }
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
                "solver {} ({knobs})   density error {:.2} % (max {:.1} %, compression {:.2} %)   real time x{:.2}",
                report.solver,
                report.density_error_mean_pct,
                report.density_error_max_pct,
                report.compression_mean_pct,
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
                if ui.button("Export OBJ + PLY + CSV (E)").clicked() {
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
                    ("grab", Some(ToolAction::Grab)),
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
            if let Some(a) = &adapter {
                ui.small(format!("renderer: {}", super::backend_name(a)));
            }
            ui.small("H: every key");
        });
    let rect = shown.map(|r| r.response.rect);
    ctx.data_mut(|d| d.insert_temp(panel_rect_id(), rect));
    Ok(())
}

/// Where [`panel`] leaves the rectangle it drew this frame (egui's temporary data), for
/// [`frame_beside_panel`].
fn panel_rect_id() -> egui::Id {
    egui::Id::new("tidepool panel rect")
}

#[cfg(test)]
mod tests {
    use super::{BudgetOnReset, Export, ResetRequested, export, reset};
    use crate::plugin::FluidState;
    use crate::plugin::{BudgetSource, ParticleBudget};
    use crate::scene;
    use crate::surface::SurfaceMesh;
    use bevy::prelude::World;
    use bevy_egui::egui;

    /// The panel's one font (egui's Ubuntu Light) for both families, and a glyph in it for
    /// every character outside ASCII in the code (not the comments) of the panel and of the
    /// solver and health texts it shows. Read from the font's character map: egui's own
    /// `has_glyph` cannot tell with one font, whose face is also its replacement glyph's.
    #[test]
    fn the_panel_font_has_every_symbol_the_labels_use() {
        use skrifa::MetadataProvider;
        let fonts = super::panel_font_definitions();
        for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
            assert_eq!(
                fonts.families.get(&family),
                Some(&vec![super::PANEL_FONT.to_owned()]),
                "{family:?} uses the panel font alone"
            );
        }
        let data: &[u8] = &fonts.font_data[super::PANEL_FONT].font;
        let font = skrifa::FontRef::new(data).expect("the panel font parses");
        let charmap = font.charmap();
        let sources = [
            include_str!("ui.rs"),
            include_str!("../sph/pressure/mod.rs"),
            include_str!("../sph/health.rs"),
        ];
        let mut used = std::collections::BTreeSet::new();
        for text in sources {
            for line in text.lines().filter(|l| !l.trim_start().starts_with("//")) {
                let code = line.split(" // ").next().unwrap_or(line);
                used.extend(code.chars().filter(|c| !c.is_ascii()));
            }
        }
        assert!(
            used.contains(&'Δ') && used.contains(&'ρ'),
            "the panel's labels name Δ and ρ, found only {used:?}"
        );
        let missing: String = used.iter().filter(|&&c| charmap.map(c).is_none()).collect();
        assert!(
            missing.is_empty(),
            "the panel font has no glyph for {missing:?} (of {:?})",
            used.iter().collect::<String>()
        );
    }

    #[test]
    fn export_writes_the_surface_and_the_particles_in_two_formats() {
        let text = scene::bundled::text("dam_break").expect("bundled");
        let built = scene::build(&scene::load_str(text, "dam_break.ron", &[]).unwrap()).unwrap();
        let fluid = built.fluids[0].1.clone();
        let n = fluid.len();
        let dir = std::env::temp_dir().join(format!("tidepool-export-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut world = World::new();
        world.spawn(FluidState(fluid));
        world.insert_resource(Export {
            dir: dir.clone(),
            requested: true,
            count: 0,
            last: None,
            meshers: Vec::new(),
            mesh: SurfaceMesh::default(),
        });
        export(&mut world);
        let read = |name: &str| {
            std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
        };
        let csv = read("particles_00000.csv");
        assert_eq!(
            csv.lines().count(),
            n + 1,
            "the CSV has a header and one row per particle"
        );
        assert_eq!(
            csv.lines().next(),
            Some("x,y,z,vx,vy,vz,density,pressure,surface"),
            "the CSV's columns are tidepool run's"
        );
        let ply = read("particles_00000.ply");
        assert!(
            ply.contains(&format!("element vertex {n}")),
            "the PLY holds every particle"
        );
        let obj = read("surface_00000.obj");
        let faces = obj.lines().filter(|l| l.starts_with("f ")).count();
        assert!(faces > 100, "the OBJ holds the surface: {faces} triangles");
        let w = world.resource::<Export>();
        assert_eq!(w.count, 1, "the next export gets the next number");
        assert!(
            w.last.as_deref().is_some_and(|m| m.starts_with("exported")),
            "the panel says what it wrote: {:?}",
            w.last
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_reset_at_a_new_count_lays_the_scene_at_that_budget() {
        let text = scene::bundled::text("pool").expect("the pool is bundled");
        let pool = scene::load_str(text, "pool.ron", &[]).expect("the pool loads");
        let count = |world: &mut World| -> usize {
            world
                .query::<&FluidState>()
                .iter(world)
                .map(|s| s.0.len())
                .sum()
        };
        let mut world = World::new();
        world.init_resource::<ResetRequested>();
        world.init_resource::<BudgetOnReset>();
        crate::plugin::spawn_scene(&mut world, &pool).expect("the pool spawns");
        world.flush();
        let n0 = count(&mut world);
        let want = 3 * n0 as u64;
        world.resource_mut::<BudgetOnReset>().particles = Some(want);
        reset(&mut world);
        world.flush();
        let n = count(&mut world) as f64;
        assert!(
            (n / want as f64 - 1.0).abs() < 0.1,
            "a reset at {want} particles laid {n} (the scene's own: {n0})"
        );
        let b = world.resource::<ParticleBudget>();
        assert_eq!(
            (b.particles, b.source),
            (Some(want), BudgetSource::Count),
            "the world's budget is the panel's count"
        );
        assert!(world.resource::<BudgetOnReset>().error.is_none());
    }
}
