//! The SPH core alone, no Bevy: a dam break stepped with DFSPH and adaptive time steps,
//! printing the surge front and the compression. `cargo run --release --no-default-features --example core_dam_break`

use tidepool::glam::Vec3;
use tidepool::sph::{BoxContainer, Fluid, FluidParams, FluidStats, Solver};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Water at 2 cm spacing with the play scenes' solver setting: DFSPH at 0.3 % density
    // error, Courant number 0.6, dt up to 10 ms.
    let params = FluidParams::water().with_play_solver();
    // A tank 1.2 m long; the water column 0.3 m wide and 0.4 m high at its left end.
    let container = BoxContainer::new(Vec3::ZERO, Vec3::new(1.2, 0.6, 0.2), 0.0)?;
    let mut fluid = Fluid::block(params, Vec3::ZERO, Vec3::new(0.3, 0.4, 0.2), Vec3::ZERO)?;
    let mut solver = Solver::new();
    println!("{} particles", fluid.len());
    let mut next = 0.0;
    while fluid.time() < 1.0 {
        solver.step(&mut fluid, &container, &[])?;
        if fluid.time() >= next {
            let front = fluid.particles.highest().x;
            let stats = FluidStats::measure(&fluid, &container);
            println!(
                "t = {:.2} s  front x = {front:.3} m  compression {:.2} %  ({} steps)",
                fluid.time(),
                stats.compression_mean_pct,
                fluid.steps()
            );
            next += 0.1;
        }
    }
    Ok(())
}
