//! Equations of state of the explicit methods: the pressure follows from the density alone.
//!
//! The fused force pass applies eq. 10's symmetric form, which yields `½ ∇p / ρ` in the bulk
//! (see [`super`]); [`force_pressure`] is what goes into it, [`pressure`] the physical
//! pressure that force applies (half of it).

use super::PressureMethod;
use crate::sph::params::FluidParams;

/// The pressure the fused force pass of [`crate::sph::forces`] uses at density `rho`, in Pa:
/// twice the physical pressure. Müller's method uses its state equation as written
/// (`k (ρ − ρ0)`, eq. 12), so its physical pressure is `½ k (ρ − ρ0)`; Tait's
/// `B ((ρ/ρ0)⁷ − 1)` (Becker & Teschner 2007, eq. 7, `B = ρ0 c² / 7`) is the physical pressure
/// and enters doubled. Negative pressure is clamped to 0 if the parameters say so. Implicit
/// methods: 0 (the solve provides the pressure).
#[inline]
pub fn force_pressure(params: &FluidParams, rho: f32) -> f32 {
    let rho0 = params.rest_density;
    let p = match params.method {
        PressureMethod::Muller2003 => params.gas_constant * (rho - rho0),
        PressureMethod::Tait(t) => {
            let b = rho0 * t.speed_of_sound * t.speed_of_sound / 7.0;
            2.0 * b * ((rho / rho0).powi(7) - 1.0)
        }
        PressureMethod::Dfsph(_) | PressureMethod::Pbf(_) => 0.0,
    };
    if params.clamp_negative_pressure {
        p.max(0.0)
    } else {
        p
    }
}

/// The physical pressure at density `rho` (Pa): half of [`force_pressure`].
#[inline]
pub fn pressure(params: &FluidParams, rho: f32) -> f32 {
    0.5 * force_pressure(params, rho)
}

/// The speed of sound of an explicit method in m/s (`c² = dp/dρ` of the pressure the force
/// applies: `k/2` for Müller's, `c²` for Tait's), `None` for the implicit ones.
pub fn sound_speed(params: &FluidParams) -> Option<f32> {
    match params.method {
        PressureMethod::Muller2003 => Some((0.5 * params.gas_constant).sqrt()),
        PressureMethod::Tait(t) => Some(t.speed_of_sound),
        PressureMethod::Dfsph(_) | PressureMethod::Pbf(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::pressure::TaitParams;

    #[test]
    fn state_equations_give_the_documented_pressures() {
        let mut p = FluidParams::water();
        let rho0 = p.rest_density;
        let rho = rho0 * 1.01;
        let muller = pressure(&p, rho);
        let expected = 0.5 * p.gas_constant * (rho - rho0);
        assert!(
            (muller - expected).abs() < 1e-3 * expected,
            "Müller: {muller} Pa, expected ½ k (ρ − ρ0) = {expected} Pa"
        );
        assert_eq!(pressure(&p, 0.9 * rho0), 0.0, "clamped below ρ0");
        p.method = PressureMethod::Tait(TaitParams {
            speed_of_sound: 20.0,
        });
        let tait = pressure(&p, rho);
        // Linearised: p ≈ c² (ρ − ρ0) for small compressions.
        let linear = 400.0 * (rho - rho0);
        assert!(
            (tait / linear - 1.0).abs() < 0.05,
            "Tait: {tait} Pa, c²Δρ = {linear} Pa"
        );
        assert_eq!(sound_speed(&p), Some(20.0));
        p.clamp_negative_pressure = false;
        assert!(pressure(&p, 0.99 * rho0) < 0.0, "tension when not clamped");
    }
}
