//! A custom force field from your own system: a whirlpool whose centre circles the tank, moved
//! each tick before the fluid steps (`FluidSystems::Step`); the water's angular momentum
//! about the tank's axis shows it turning. `cargo run --release --no-default-features --features bevy --example custom_field`

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use std::time::Duration;
use tidepool::plugin::prelude::*;

/// Marks the field your system moves.
#[derive(Component)]
struct Whirlpool;

const CENTRE: Vec3 = Vec3::new(0.3, 0.1, 0.3);

/// Your system: the field's centre goes round a 10 cm circle every 4 s.
fn move_whirlpool(time: Res<Time>, mut fields: Query<&mut FluidForceField, With<Whirlpool>>) {
    let a = time.elapsed_secs() * std::f32::consts::TAU / 4.0;
    for mut f in &mut fields {
        f.0.field.position = CENTRE + 0.1 * Vec3::new(a.cos(), 0.0, a.sin());
    }
}

fn main() {
    let tick = Duration::from_secs_f64(1.0 / 60.0);
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, FluidPlugin::default()))
        .insert_resource(TimeUpdateStrategy::ManualDuration(tick))
        .insert_resource(Time::<Fixed>::from_duration(tick))
        .add_systems(FixedUpdate, move_whirlpool.before(FluidSystems::Step));
    app.finish();
    app.cleanup();

    let mut params = FluidParams::water_with_spacing(0.03);
    params.method = PressureMethod::Dfsph(Default::default());
    (params.cfl, params.dt) = (Some(0.6), 0.01);
    let container = BoxContainer::new(Vec3::ZERO, Vec3::new(0.6, 0.4, 0.6), 0.0).unwrap();
    let water = Fluid::block(params, Vec3::ZERO, Vec3::new(0.6, 0.15, 0.6), Vec3::ZERO).unwrap();
    let commands = &mut app.world_mut().commands();
    let fluid = spawn_fluid(commands, "water", water, container);
    // A swirl of 20 m/s² at its centre, fading to nothing 25 cm out, on from t = 0 for ever.
    let field = ForceField::new(FieldKind::Swirl { axis: Vec3::Y }, CENTRE, 0.25, 20.0).unwrap();
    commands.spawn((
        Whirlpool,
        FluidForceField(TimedField {
            field,
            start: 0.0,
            stop: None,
        }),
    ));
    app.world_mut().flush();

    for tick in 1..=180 {
        app.update();
        if tick % 30 == 0 {
            let state = app.world().get::<FluidState>(fluid).unwrap();
            let p = &state.0.particles;
            // L_y = Σ m ((x − c) × v)_y about the tank's vertical axis.
            let l: f32 = (0..p.len())
                .map(|i| {
                    let r = p.position[i] - CENTRE;
                    (r.z * p.velocity[i].x - r.x * p.velocity[i].z) * state.0.particle_mass()
                })
                .sum();
            let t = app.world().resource::<FluidClock>().time;
            println!("t = {t:.1} s  angular momentum about +y: {l:.4} kg·m²/s");
        }
    }
}
