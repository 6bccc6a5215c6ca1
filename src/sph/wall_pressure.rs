//! The pressure a user reads at the container's walls: what the CSV, PLY and the pressure
//! colour show.
//!
//! A particle within h of a box wall has part of its kernel in the wall, whose continuum
//! terms ([`super::boundary`]) stand in for the missing neighbours. Each solver finds the
//! pressure that holds the water up through those terms, and at the first layers it is not
//! the pressure of the water there: the wall pushes with the particle's own pressure on a
//! kernel share smaller than a full neighbourhood's, so a settled tank's floor layer carries
//! about twice ρ0 g d. What the water's pressure is at those particles follows from the
//! water farther in: Adami, Hu & Adams 2012 ("A generalized wall boundary condition for
//! smoothed particle hydrodynamics", eq. 27) extrapolate it to a wall particle from the fluid
//! around it with the hydrostatic term,
//!
//! `p_i = Σ_j (p_j + ρ_j g·(x_i − x_j)) W_ij / Σ_j W_ij`,
//!
//! here over the particles `j` at least h from every wall (whose sums the walls do not
//! touch), within 2h of `i`, with poly6's shape at that radius. A still wall has no
//! acceleration of its own, so Adami's `(g − a_w)` is `g`. The step itself never reads this:
//! it is the output's pressure, not the solver's.

use super::{BoxContainer, Fluid};
use glam::Vec3;
use std::collections::HashMap;

/// Distance from `p` to the nearest wall of `c`.
fn wall_distance(c: &BoxContainer, p: Vec3) -> f32 {
    (p - c.min).min(c.max - p).min_element()
}

/// The pressure of each particle of `fluid` (in its storage order) as the output shows it:
/// [`crate::sph::ParticleSet::pressure`], except within h of a wall of `container`, where it
/// is extrapolated from the water beyond h (module doc). A particle with no such water
/// within 2h keeps its own.
pub fn extrapolated_pressure(fluid: &Fluid, container: &BoxContainer) -> Vec<f32> {
    let p = &fluid.particles;
    let mut out = p.pressure.clone();
    let h = fluid.params().smoothing_radius;
    let reach = 2.0 * h;
    let g = fluid.params().gravity;
    let near: Vec<usize> = (0..p.len())
        .filter(|&i| wall_distance(container, p.position[i]) < h)
        .collect();
    if near.is_empty() {
        return out;
    }
    let cell = |x: Vec3| (x / reach).floor().as_ivec3();
    let mut sources: HashMap<glam::IVec3, Vec<u32>> = HashMap::new();
    for i in 0..p.len() {
        let x = p.position[i];
        if x.is_finite() && wall_distance(container, x) >= h {
            sources.entry(cell(x)).or_default().push(i as u32);
        }
    }
    let r2 = reach * reach;
    for i in near {
        let xi = p.position[i];
        if !xi.is_finite() {
            continue;
        }
        let c = cell(xi);
        let (mut sum, mut weight) = (0.0f64, 0.0f64);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(list) = sources.get(&(c + glam::IVec3::new(dx, dy, dz))) else {
                        continue;
                    };
                    for &j in list {
                        let j = j as usize;
                        let d = xi - p.position[j];
                        let q = d.length_squared();
                        if q >= r2 {
                            continue;
                        }
                        let w = ((r2 - q) as f64).powi(3);
                        let hydro = p.density[j] as f64 * g.dot(d) as f64;
                        sum += (p.pressure[j] as f64 + hydro) * w;
                        weight += w;
                    }
                }
            }
        }
        if weight > 0.0 {
            let v = (sum / weight) as f32;
            out[i] = if fluid.params().clamp_negative_pressure {
                v.max(0.0)
            } else {
                v
            };
        }
    }
    out
}
