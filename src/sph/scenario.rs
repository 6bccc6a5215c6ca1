//! Ready-made set-ups used by the tests, the benchmark and the command line until scene files
//! exist: a resting tank and a dam break, each sized by particle count.

use super::boundary::BoxContainer;
use super::fluid::{Fluid, FluidError};
use super::params::FluidParams;
use glam::Vec3;

/// A fluid in its container.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The fluid.
    pub fluid: Fluid,
    /// Its container.
    pub container: BoxContainer,
}

/// A dam break with about `n` particles: a water column of aspect 1 : 2 : 1 (width : height :
/// depth) against the left wall of a tank four column-widths long.
pub fn dam_break(params: FluidParams, n: usize) -> Result<Scenario, FluidError> {
    let s = params.spacing;
    // Column nx × 2nx × nx particles.
    let nx = ((n.max(2) as f32 / 2.0).cbrt().round() as usize).max(1);
    let w = nx as f32 * s;
    let column = Vec3::new(w, 2.0 * w, w);
    let container = BoxContainer::new(Vec3::ZERO, Vec3::new(4.0 * w, 2.5 * w, w), 0.0)
        .map_err(|e| FluidError::Region(e.0))?;
    let fluid = Fluid::block(params, Vec3::ZERO, column, Vec3::ZERO)?;
    Ok(Scenario { fluid, container })
}

/// A resting tank with about `n` particles: a block of water as wide as its box and
/// `aspect_height` times as high as wide, in a box half again as high, that only has to settle.
pub fn resting_tank(
    params: FluidParams,
    n: usize,
    aspect_height: f32,
) -> Result<Scenario, FluidError> {
    let s = params.spacing;
    let nx = ((n.max(1) as f32 / aspect_height).cbrt().round() as usize).max(1);
    let ny = ((nx as f32 * aspect_height).round() as usize).max(1);
    let w = nx as f32 * s;
    let hgt = ny as f32 * s;
    let container = BoxContainer::new(Vec3::ZERO, Vec3::new(w, 1.5 * hgt, w), 0.0)
        .map_err(|e| FluidError::Region(e.0))?;
    let fluid = Fluid::block(params, Vec3::ZERO, Vec3::new(w, hgt, w), Vec3::ZERO)?;
    Ok(Scenario { fluid, container })
}
