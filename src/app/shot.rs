//! Offscreen screenshots of a scene: a Bevy app with the render plugins and no window (the
//! camera renders into an image), the scene stepped for a while and then paused, one PNG per
//! render mode, switched live in the same app. On a machine without a GPU this runs on Mesa's
//! lavapipe (Vulkan on the CPU). Used by the screenshot tests, the README images and
//! `tidepool shot`.

use super::{ColourMode, FluidViewPlugin, RenderMode, StagePlugin, ViewSettings, scene_camera};
use crate::plugin::{
    FluidClock, FluidContainer, FluidState, SandboxPlugins, SpawnError, spawn_scene,
};
use crate::scene::Scene;
use bevy::app::PluginsState;
use bevy::camera::RenderTarget;
use bevy::prelude::*;
use bevy::render::RenderApp;
use bevy::render::pipelined_rendering::PipelinedRenderingPlugin;
use bevy::render::render_resource::{PipelineCache, TextureFormat, TextureUsages};
use bevy::render::view::NoIndirectDrawing;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::time::TimeUpdateStrategy;
use bevy::window::ExitCondition;
use bevy::winit::WinitPlugin;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What to render.
#[derive(Clone, Debug)]
pub struct ShotOptions {
    /// Image size in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Simulated seconds before the pictures (then the fluid is paused).
    pub seconds: f64,
    /// One picture per mode, in this order.
    pub modes: Vec<RenderMode>,
    /// The colour mode of all pictures.
    pub colour: ColourMode,
    /// Where the PNGs go (`<scene>_<mode>.png`); `None`: not written.
    pub out_dir: Option<PathBuf>,
}

impl Default for ShotOptions {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            seconds: 0.5,
            modes: RenderMode::ALL.to_vec(),
            colour: ColourMode::Water,
            out_dir: None,
        }
    }
}

/// One rendered picture.
#[derive(Clone, Debug)]
pub struct Shot {
    /// Its render mode.
    pub mode: RenderMode,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// sRGB pixels, 4 bytes each, row by row from the top.
    pub rgba: Vec<u8>,
    /// The particles' bounding rectangle on screen: [x0, y0, x1, y1] in pixels.
    pub fluid_rect: [f32; 4],
    /// Where the PNG went, if written.
    pub path: Option<PathBuf>,
}

/// Pixel classes of a shot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelCount {
    /// Water-coloured pixels inside the fluid's rectangle.
    pub water_inside: usize,
    /// Pixels inside the fluid's rectangle.
    pub inside: usize,
    /// Water-coloured pixels outside the rectangle grown by the margin.
    pub water_outside: usize,
    /// Pixels outside the grown rectangle.
    pub outside: usize,
    /// Background pixels (grey: sky, floor, frame, shadows) outside the grown rectangle.
    pub background_outside: usize,
    /// Pixels of the surface highlight inside the rectangle.
    pub highlight_inside: usize,
}

/// Whether an sRGB pixel is water-coloured: clearly blue (the tint [`super::colour::WATER`]
/// lit and shaded); the sky, floor, frame and bodies are grey or orange.
pub fn is_water(p: [u8; 4]) -> bool {
    let [r, g, b] = [p[0] as i32, p[1] as i32, p[2] as i32];
    b > r + 40 && b > g + 10 && b > 60
}

/// Whether an sRGB pixel is background: grey (the sky, the floor, the container's frame and
/// the shadows on the floor are all near-neutral).
pub fn is_background(p: [u8; 4]) -> bool {
    let (hi, lo) = (p[0].max(p[1]).max(p[2]), p[0].min(p[1]).min(p[2]));
    hi - lo <= 24
}

/// Whether an sRGB pixel is the surface particles' highlight ([`super::colour::SURFACE_HIGHLIGHT`]
/// lit and shaded): yellow.
pub fn is_highlight(p: [u8; 4]) -> bool {
    let [r, g, b] = [p[0] as i32, p[1] as i32, p[2] as i32];
    r > 120 && g > 80 && b < r - 60
}

impl Shot {
    /// Counts water and sky pixels inside the fluid's rectangle and outside it grown by
    /// `margin` pixels.
    pub fn count(&self, margin: f32) -> PixelCount {
        let [x0, y0, x1, y1] = self.fluid_rect;
        let mut c = PixelCount::default();
        for y in 0..self.height {
            for x in 0..self.width {
                let k = 4 * (y * self.width + x) as usize;
                let p = [
                    self.rgba[k],
                    self.rgba[k + 1],
                    self.rgba[k + 2],
                    self.rgba[k + 3],
                ];
                let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
                if fx >= x0 && fx <= x1 && fy >= y0 && fy <= y1 {
                    c.inside += 1;
                    c.water_inside += is_water(p) as usize;
                    c.highlight_inside += is_highlight(p) as usize;
                } else if fx < x0 - margin
                    || fx > x1 + margin
                    || fy < y0 - margin
                    || fy > y1 + margin
                {
                    c.outside += 1;
                    c.water_outside += is_water(p) as usize;
                    c.background_outside += is_background(p) as usize;
                }
            }
        }
        c
    }
}

/// Why an offscreen screenshot failed.
#[derive(Debug, thiserror::Error)]
pub enum ShotError {
    /// Bevy found no GPU adapter.
    #[error(
        "no renderer: Bevy found no GPU adapter (on a machine without a GPU, install Mesa's lavapipe: apt-get install mesa-vulkan-drivers)"
    )]
    NoRenderer,
    /// The scene did not spawn.
    #[error(transparent)]
    Spawn(#[from] SpawnError),
    /// The renderer did not deliver a picture.
    #[error("{0}")]
    Render(&'static str),
    /// The camera sees no particle.
    #[error("no particle is in view")]
    NothingInView,
    /// The scene spawned no fluid to frame.
    #[error("the scene has no fluid")]
    NoFluid,
    /// The camera entity is missing.
    #[error("the camera: {0}")]
    Camera(String),
    /// A PNG could not be written.
    #[error("cannot write {}: {reason}", path.display())]
    Write {
        /// The file or folder.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
}

/// Renders `scene` offscreen: steps it `options.seconds`, pauses it, then one picture per
/// mode. Errors: no GPU adapter (on a machine without one, install Mesa's lavapipe:
/// `mesa-vulkan-drivers`), a scene that does not spawn, a picture that never came.
pub fn render(scene: &Scene, options: &ShotOptions) -> Result<Vec<Shot>, ShotError> {
    const TICK: f64 = 1.0 / 60.0;
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: ExitCondition::DontExit,
                ..default()
            })
            .disable::<WinitPlugin>()
            // The render world stays in this thread, so its pipeline cache can be asked.
            .disable::<PipelinedRenderingPlugin>(),
    )
    .add_plugins((SandboxPlugins, FluidViewPlugin, StagePlugin))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        TICK,
    )))
    .insert_resource(Time::<Fixed>::from_seconds(TICK))
    .insert_resource(ViewSettings {
        colour: options.colour,
        ..default()
    });
    while app.plugins_state() == PluginsState::Adding {
        bevy::tasks::tick_global_task_pools_on_main_thread();
    }
    app.finish();
    app.cleanup();
    if app.get_sub_app(RenderApp).is_none() {
        return Err(ShotError::NoRenderer);
    }
    // A few empty frames first, so Bevy's shader library has loaded before the splat
    // pipeline is specialised (otherwise its first try logs a missing import).
    for _ in 0..10 {
        app.update();
    }
    spawn_scene(app.world_mut(), scene)?;

    let world = app.world_mut();
    let mut target = Image::new_target_texture(
        options.width,
        options.height,
        TextureFormat::Rgba8UnormSrgb,
        None,
    );
    target.texture_descriptor.usage |= TextureUsages::COPY_SRC;
    let image = world.resource_mut::<Assets<Image>>().add(target);
    let container = world
        .query::<&FluidContainer>()
        .iter(world)
        .next()
        .map(|c| c.0)
        .ok_or(ShotError::NoFluid)?;
    let (transform, fov) = scene_camera(Some(scene), &container);
    let camera = world
        .spawn((
            Camera3d::default(),
            super::tonemapping(),
            RenderTarget::Image(image.clone().into()),
            transform,
            Projection::Perspective(PerspectiveProjection { fov, ..default() }),
            NoIndirectDrawing,
        ))
        .id();

    let steps = (options.seconds / TICK).round() as u32;
    for _ in 0..steps {
        app.update();
    }
    app.world_mut().resource_mut::<FluidClock>().paused = true;

    let mut shots = Vec::new();
    for &mode in &options.modes {
        app.world_mut().resource_mut::<ViewSettings>().mode = mode;
        settle(&mut app)?;
        let rgba = capture(&mut app, &image)?;
        let fluid_rect = project_particles(app.world_mut(), camera)?;
        let path = match &options.out_dir {
            Some(dir) => {
                let path = dir.join(format!("{}_{}.png", file_stem(&scene.name), mode.name()));
                write_png(&path, options.width, options.height, &rgba)?;
                Some(path)
            }
            None => None,
        };
        shots.push(Shot {
            mode,
            width: options.width,
            height: options.height,
            rgba,
            fluid_rect,
            path,
        });
    }
    Ok(shots)
}

fn file_stem(name: &str) -> String {
    let stem = Path::new(name)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| name.to_owned());
    stem.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Frames until no render pipeline is still compiling (at least a few, so a mode switch has
/// reached the render world and queued its pipelines).
fn settle(app: &mut App) -> Result<(), ShotError> {
    let mut quiet = 0;
    for _ in 0..600 {
        app.update();
        let cache = app
            .get_sub_app(RenderApp)
            .ok_or(ShotError::Render("the renderer went away"))?
            .world()
            .resource::<PipelineCache>();
        if cache.waiting_pipelines().next().is_none() {
            quiet += 1;
            if quiet >= 4 {
                return Ok(());
            }
        } else {
            quiet = 0;
        }
    }
    Err(ShotError::Render(
        "render pipelines still compiling after 600 frames",
    ))
}

fn capture(app: &mut App, image: &Handle<Image>) -> Result<Vec<u8>, ShotError> {
    let slot: Arc<Mutex<Option<Image>>> = Arc::default();
    let sink = slot.clone();
    app.world_mut()
        .spawn(Screenshot::image(image.clone()))
        .observe(move |captured: On<ScreenshotCaptured>| {
            if let Ok(mut s) = sink.lock() {
                *s = Some(captured.image.clone());
            }
        });
    for _ in 0..60 {
        app.update();
        let taken = slot.lock().map(|mut s| s.take()).unwrap_or(None);
        if let Some(img) = taken {
            let data = img
                .data
                .ok_or(ShotError::Render("the screenshot has no pixels"))?;
            return Ok(data);
        }
    }
    Err(ShotError::Render(
        "the screenshot never came back from the GPU",
    ))
}

/// The screen rectangle of all particles, through the camera.
fn project_particles(world: &mut World, camera: Entity) -> Result<[f32; 4], ShotError> {
    let (cam, gt) = world
        .query::<(&Camera, &GlobalTransform)>()
        .get(world, camera)
        .map_err(|e| ShotError::Camera(e.to_string()))?;
    let (cam, gt) = (cam.clone(), *gt);
    let mut rect = [
        f32::INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
    ];
    for f in world.query::<&FluidState>().iter(world) {
        for &p in &f.0.particles.position {
            if let Ok(v) = cam.world_to_viewport(&gt, p) {
                rect = [
                    rect[0].min(v.x),
                    rect[1].min(v.y),
                    rect[2].max(v.x),
                    rect[3].max(v.y),
                ];
            }
        }
    }
    if rect[0] > rect[2] {
        return Err(ShotError::NothingInView);
    }
    Ok(rect)
}

/// Writes sRGB pixels as a PNG.
pub fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<(), ShotError> {
    let fail = |path: &Path, reason: String| ShotError::Write {
        path: path.to_path_buf(),
        reason,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
    }
    let img = image::RgbaImage::from_raw(width, height, rgba.to_vec())
        .ok_or_else(|| fail(path, "pixel buffer of the wrong size".into()))?;
    img.save(path).map_err(|e| fail(path, e.to_string()))
}
