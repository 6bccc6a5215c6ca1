//! The render layer: which splats each mode draws (no GPU needed), and offscreen screenshots
//! of every mode (Mesa's lavapipe where there is no GPU: `.ci/deps` installs it) in which the
//! water covers the particles' part of the picture and the background is elsewhere. The
//! PNGs stay in `target/screenshots/` to be looked at.

use glam::Vec3;
use std::path::{Path, PathBuf};
use tidepool::app::colour::{SURFACE_HIGHLIGHT, WATER};
use tidepool::app::shot::{self, ShotOptions};
use tidepool::app::{ColourMode, DROPLET_DENSITY, RenderMode, ViewSettings, fill_splats};
use tidepool::sph::{FluidParams, Solver, scenario};

fn settled_drop() -> (tidepool::sph::Fluid, tidepool::sph::BoxContainer) {
    // A block falling into a tank, 0.15 s in: surface particles, splashes and droplets.
    let mut s = scenario::dam_break(FluidParams::water(), 3000).unwrap();
    let mut solver = Solver::new();
    for _ in 0..150 {
        solver.step(&mut s.fluid, &s.container, &[]).unwrap();
    }
    (s.fluid, s.container)
}

#[test]
fn each_mode_draws_the_splats_the_paper_describes() {
    let (fluid, _) = settled_drop();
    let p = &fluid.particles;
    let n = p.len();
    let rho0 = fluid.params().rest_density;
    let mut out = Vec::new();
    let mut settings = ViewSettings {
        mode: RenderMode::Particles,
        ..Default::default()
    };
    fill_splats(&fluid, &settings, &mut out);
    assert_eq!(out.len(), n, "particles mode: one ball per particle");
    assert!(out.iter().all(|s| s.oriented == 0.0 && s.colour == WATER));

    settings.mode = RenderMode::Splats;
    fill_splats(&fluid, &settings, &mut out);
    let droplets = (0..n)
        .filter(|&i| p.density[i] < DROPLET_DENSITY * rho0)
        .count();
    let surface = (0..n)
        .filter(|&i| p.density[i] >= DROPLET_DENSITY * rho0 && p.surface[i])
        .count();
    assert!(surface > 0, "no surface particles after 0.15 s");
    assert!(surface < n / 2, "{surface} of {n} particles on the surface");
    assert_eq!(
        out.len(),
        surface + droplets,
        "splats mode: a disc per surface particle and a ball per droplet"
    );
    let discs: Vec<_> = out.iter().filter(|s| s.oriented == 1.0).collect();
    assert_eq!(discs.len(), surface);
    // Each disc faces −n of its particle (eq. 24: n points into the fluid).
    for d in &discs {
        let i = p
            .position
            .iter()
            .position(|x| x.to_array() == d.centre)
            .expect("a disc at a particle");
        let want = (-p.normal[i]).normalize();
        let got = Vec3::from_array(d.normal);
        assert!(
            got.dot(want) > 0.999,
            "disc of particle {i} faces {got}, −n is {want}"
        );
    }

    settings.mode = RenderMode::SurfaceParticles;
    fill_splats(&fluid, &settings, &mut out);
    assert_eq!(out.len(), n);
    let highlighted = out.iter().filter(|s| s.colour == SURFACE_HIGHLIGHT).count();
    assert_eq!(
        highlighted,
        p.surface.iter().filter(|s| **s).count(),
        "surface-particles mode highlights exactly the surface particles"
    );

    settings.mode = RenderMode::Surface;
    fill_splats(&fluid, &settings, &mut out);
    assert!(out.is_empty(), "surface mode draws no splats");
}

#[test]
fn colour_modes_follow_the_particle_quantities() {
    let (fluid, _) = settled_drop();
    let p = &fluid.particles;
    let mut out = Vec::new();
    let mut settings = ViewSettings {
        mode: RenderMode::Particles,
        colour: ColourMode::Speed,
        ..Default::default()
    };
    fill_splats(&fluid, &settings, &mut out);
    // The fastest particle is the brightest, the slowest the darkest.
    let lum = |c: [u8; 4]| c[0] as u32 + c[1] as u32 + c[2] as u32;
    let speed = |i: usize| p.velocity[i].length();
    let fast = (0..p.len())
        .max_by(|&a, &b| speed(a).total_cmp(&speed(b)))
        .unwrap();
    let slow = (0..p.len())
        .min_by(|&a, &b| speed(a).total_cmp(&speed(b)))
        .unwrap();
    assert!(
        lum(out[fast].colour) > lum(out[slow].colour),
        "speed {:.2} m/s drawn {:?}, {:.2} m/s drawn {:?}",
        speed(fast),
        out[fast].colour,
        speed(slow),
        out[slow].colour
    );
    settings.colour = ColourMode::DensityError;
    fill_splats(&fluid, &settings, &mut out);
    let rho0 = fluid.params().rest_density;
    for (i, splat) in out.iter().enumerate() {
        let e = (p.density[i] - rho0) / rho0;
        let c = splat.colour;
        if e > 0.5 * settings.density_error_range {
            assert!(
                c[0] > c[2],
                "compressed particle {i} ({e:+.3}) drawn {c:?}, not red"
            );
        } else if e < -0.5 * settings.density_error_range {
            assert!(
                c[2] > c[0],
                "expanded particle {i} ({e:+.3}) drawn {c:?}, not blue"
            );
        }
    }
}

fn screenshots_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/screenshots")
}

#[test]
fn screenshots_of_every_mode_show_the_water_where_the_particles_are() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/validation/resting_tank.ron");
    // Seen from above at 45°, so the free surface (all that splats show) faces the camera.
    let camera = "camera=(position: (0.2, 1.05, 1.05), look_at: (0.2, 0.2, 0.2), fov_degrees: 45)";
    let scene = tidepool::scene::load_file(&file, &[camera.to_string()]).unwrap();
    let options = ShotOptions {
        seconds: 0.2,
        out_dir: Some(screenshots_dir()),
        ..Default::default()
    };
    let shots = shot::render(&scene, &options).expect("offscreen rendering (lavapipe?)");
    assert_eq!(shots.len(), RenderMode::ALL.len());
    let counts: Vec<_> = shots.iter().map(|s| s.count(12.0)).collect();
    for (s, c) in shots.iter().zip(&counts) {
        println!("{}: {c:?}, rectangle {:?}", s.mode.name(), s.fluid_rect);
    }
    for (s, c) in shots.iter().zip(&counts) {
        let name = s.mode.name();
        let frac = |k: usize, of: usize| k as f64 / of as f64;
        // The tank's water is a box: its picture fills most of its bounding rectangle (the
        // rectangle's corners are outside the box's outline). Splats show the free surface
        // only (the top, seen from above); surface-particles mode draws the top in the
        // highlight colour and dims the interior.
        let (shown, min_cover) = match s.mode {
            RenderMode::Splats => (c.water_inside, 0.3),
            RenderMode::SurfaceParticles => (c.water_inside + c.highlight_inside, 0.5),
            _ => (c.water_inside, 0.7),
        };
        let cover = frac(shown, c.inside);
        assert!(
            cover > min_cover,
            "{name}: the fluid covers {:.0} % of the particles' rectangle (want > {:.0} %): {:?}",
            100.0 * cover,
            100.0 * min_cover,
            s.path
        );
        if s.mode == RenderMode::SurfaceParticles {
            let top = frac(c.highlight_inside, c.inside);
            assert!(
                top > 0.1,
                "{name}: the highlighted surface covers {:.0} % of the rectangle: {:?}",
                100.0 * top,
                s.path
            );
        } else {
            assert_eq!(
                c.highlight_inside * 100 / c.inside,
                0,
                "{name}: highlight colour drawn"
            );
        }
        let stray = frac(c.water_outside, c.outside);
        assert!(
            stray < 0.002,
            "{name}: {:.2} % water-coloured pixels away from the particles: {:?}",
            100.0 * stray,
            s.path
        );
        let background = frac(c.background_outside, c.outside);
        assert!(
            background > 0.95,
            "{name}: only {:.1} % of the picture away from the water is background: {:?}",
            100.0 * background,
            s.path
        );
        assert!(
            s.path.as_ref().is_some_and(|p| p.exists()),
            "{name}: PNG not written"
        );
    }
}

/// Area of a Bevy triangle mesh, m².
fn mesh_area(mesh: &bevy::prelude::Mesh) -> f64 {
    use bevy::mesh::VertexAttributeValues;
    let Some(VertexAttributeValues::Float32x3(p)) =
        mesh.attribute(bevy::prelude::Mesh::ATTRIBUTE_POSITION)
    else {
        panic!("no positions");
    };
    let p: Vec<Vec3> = p.iter().map(|a| Vec3::from_array(*a)).collect();
    let idx: Vec<usize> = match mesh.indices() {
        Some(i) => i.iter().collect(),
        None => (0..p.len()).collect(),
    };
    idx.chunks(3)
        .map(|t| 0.5 * (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]).length() as f64)
        .sum()
}

#[test]
fn bodies_are_drawn_with_their_collider_shapes() {
    use tidepool::app::shape_mesh;
    use tidepool::sph::Shape;
    let shapes = [
        ("ball", Shape::Ball { radius: 0.1 }),
        (
            "cuboid",
            Shape::Cuboid {
                half_extents: Vec3::new(0.1, 0.05, 0.2),
            },
        ),
        (
            "capsule",
            Shape::Capsule {
                half_height: 0.1,
                radius: 0.05,
            },
        ),
        (
            "cylinder",
            Shape::Cylinder {
                half_height: 0.1,
                radius: 0.05,
            },
        ),
        ("glass", Shape::glass(0.05, 0.12, 0.005, 48).unwrap()),
    ];
    for (name, shape) in shapes {
        let (drawn, exact) = (mesh_area(&shape_mesh(&shape)), shape.area() as f64);
        assert!(
            (drawn / exact - 1.0).abs() < 0.01,
            "{name}: the drawn mesh has {drawn:.5} m², the collider {exact:.5} m²"
        );
    }
}

#[test]
fn the_view_entities_follow_the_mode_and_the_fluids_without_a_gpu() {
    use bevy::mesh::VertexAttributeValues;
    use bevy::prelude::*;
    use bevy::time::TimeUpdateStrategy;
    use tidepool::app::splat::SplatInstances;
    use tidepool::app::{FluidViewPlugin, SplatView, SurfaceView};
    use tidepool::plugin::{FluidState, SandboxPlugins, spawn_scene};
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/validation/drop.ron");
    let scene = tidepool::scene::load_file(&file, &[]).unwrap();
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        AssetPlugin::default(),
        SandboxPlugins,
    ))
    .init_asset::<Mesh>()
    .init_asset::<StandardMaterial>()
    .add_plugins(FluidViewPlugin)
    .insert_resource(TimeUpdateStrategy::ManualDuration(
        std::time::Duration::from_secs_f64(1.0 / 60.0),
    ));
    app.finish();
    app.cleanup();
    spawn_scene(app.world_mut(), &scene).unwrap();
    for _ in 0..12 {
        app.update();
    }
    let world = app.world_mut();
    let fluids: Vec<Entity> = world
        .query_filtered::<Entity, With<FluidState>>()
        .iter(world)
        .collect();
    assert_eq!(fluids.len(), 1);
    let views: Vec<(Entity, usize)> = world
        .query::<(Entity, &SplatView, &SplatInstances)>()
        .iter(world)
        .map(|(e, v, s)| {
            assert_eq!(v.fluid, fluids[0]);
            (e, s.0.len())
        })
        .collect();
    assert_eq!(views.len(), 1, "one splat entity per fluid");
    let fluid = world.get::<FluidState>(fluids[0]).unwrap().0.clone();
    let mut want = Vec::new();
    fill_splats(&fluid, &ViewSettings::default(), &mut want);
    assert_eq!(
        views[0].1,
        want.len(),
        "the splat entity holds this frame's splats"
    );

    // Live switch to the surface: the splats go, the Bevy mesh holds the marching cubes.
    world.resource_mut::<ViewSettings>().mode = RenderMode::Surface;
    app.update();
    let world = app.world_mut();
    let splats = world.get::<SplatInstances>(views[0].0).unwrap().0.len();
    assert_eq!(splats, 0, "surface mode keeps no splats");
    let (handle, triangles, vertices, visible) = {
        let mut q = world.query::<(&SurfaceView, &Mesh3d, &Visibility)>();
        let (v, m, vis) = q.single(world).unwrap();
        (
            m.0.clone(),
            v.mesh.triangles.len(),
            v.mesh.positions.len(),
            *vis,
        )
    };
    assert!(triangles > 100, "{triangles} surface triangles");
    assert_eq!(visible, Visibility::Visible);
    let meshes = world.resource::<Assets<Mesh>>();
    let mesh = meshes.get(&handle).unwrap();
    let Some(VertexAttributeValues::Float32x3(p)) = mesh.attribute(Mesh::ATTRIBUTE_POSITION) else {
        panic!("the surface mesh has no positions");
    };
    assert_eq!(
        p.len(),
        vertices,
        "the Bevy mesh has the surface's vertices"
    );
    assert_eq!(
        mesh.indices().map(|i| i.len()),
        Some(3 * triangles),
        "and its triangles"
    );

    // A fluid that goes (a scene reload) takes its views with it.
    world.entity_mut(fluids[0]).despawn();
    app.update();
    let world = app.world_mut();
    let left = world.query::<&SplatView>().iter(world).count()
        + world.query::<&SurfaceView>().iter(world).count();
    assert_eq!(left, 0, "views of a despawned fluid remain");
}

#[test]
fn the_render_layer_has_no_system_order_ambiguities() {
    use bevy::ecs::schedule::ScheduleLabel;
    use bevy::prelude::*;
    use tidepool::app::{FluidViewPlugin, StagePlugin};
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default()))
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>()
        .add_plugins((FluidViewPlugin, StagePlugin));
    crate::plugin::assert_no_ambiguities(app, &[PostUpdate.intern()]);
}
