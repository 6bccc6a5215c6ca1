//! What the fluids of one world decide together each step, whoever drives them: the common
//! time step and how a frame is cut into steps. [`super::step_coupled`] and the Bevy plugin's
//! step loop both use these, so the rules live here once.
//!
//! The fluids of a world step together, stage by stage, by the smallest of their step bounds
//! ([`super::timestep`]): each fluid's bound counts the force fields acting at its own time.
//! A driver that advances a frame of wall or schedule time cuts it into steps with
//! [`CommonStep::fit`].
//!
//! Bodies: a fluid's step takes only the bodies within its reach ([`reach`],
//! [`within_reach`]); a free body's motion within a frame is predicted from the fluid's force
//! on it, with the contacts a rigid-body engine would resolve ([`predict_free_body`]), so that
//! the fluid's next step sees it where it will be.

use super::fields::{ForceField, TimedField, active_fields};
use super::fluid::Fluid;
use super::rigid::{BodyForce, BodyMotion, MassProperties, RigidBoundary, contact};
use super::timestep::{DtChoice, max_dt_with};
use glam::Vec3;

/// The common step of the fluids of a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommonStep {
    /// The smallest of the fluids' step bounds in seconds (infinite for no fluid).
    pub dt: f32,
    /// The bound that set `dt` (`None` for no fluid).
    pub choice: Option<DtChoice>,
    /// Whether some fluid chooses its step adaptively (has a `cfl`).
    pub adaptive: bool,
    /// The smallest `dt_min` of the adaptive fluids (infinite for none).
    pub dt_min: f32,
}

impl CommonStep {
    /// The common step of `fluids`, each bounded with the fields of `timed` that act at its
    /// time ([`TimedField::acts_at`]).
    pub fn of<'a>(fluids: impl IntoIterator<Item = &'a Fluid>, timed: &[TimedField]) -> Self {
        let mut step = Self {
            dt: f32::INFINITY,
            choice: None,
            adaptive: false,
            dt_min: f32::INFINITY,
        };
        let mut fields: Vec<ForceField> = Vec::new();
        for fluid in fluids {
            active_fields(timed, fluid.time(), &mut fields);
            let c = max_dt_with(fluid, &fields);
            if fluid.params().cfl.is_some() {
                step.adaptive = true;
                step.dt_min = step.dt_min.min(fluid.params().dt_min);
            }
            if c.dt < step.dt {
                step.dt = c.dt;
                step.choice = Some(c);
            }
        }
        step
    }

    /// The next step of a frame with `remaining` seconds left, or `None` when the frame ends
    /// here. Adaptive: equal steps that end on the frame, `n = ⌈remaining / dt⌉` of them, none
    /// shorter than `dt_min`; the frame ends when less than half of `dt_min` is left. Fixed:
    /// `dt` itself; the frame ends when less than half a step is left (the rest carries into
    /// the next frame).
    pub fn fit(&self, remaining: f64) -> Option<f32> {
        if !self.dt.is_finite() {
            return None;
        }
        if self.adaptive {
            if remaining < 0.5 * self.dt_min as f64 {
                return None;
            }
            let n = (remaining / self.dt as f64).ceil().max(1.0);
            Some(((remaining / n) as f32).max(self.dt_min).min(self.dt))
        } else if remaining < 0.5 * self.dt as f64 {
            None
        } else {
            Some(self.dt)
        }
    }
}

/// The box that holds `fluid`'s particles now and after a step of `dt` at their half-step
/// velocities (`(+∞, −∞)` for no particle).
pub fn reach(fluid: &Fluid, dt: f32) -> (Vec3, Vec3) {
    let p = &fluid.particles;
    p.position.iter().zip(&p.velocity_half).fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), (x, v)| {
            let next = *x + *v * dt;
            (lo.min(*x).min(next), hi.max(*x).max(next))
        },
    )
}

/// Whether a body of `boundary` posed by `motion` can take part in a step of a fluid whose
/// particles stay in `reach` ([`reach`]): its samples come within `h` of that box. A body
/// beyond it costs the step nothing when left out.
pub fn within_reach(
    boundary: &RigidBoundary,
    motion: &BodyMotion,
    (lo, hi): (Vec3, Vec3),
    h: f32,
) -> bool {
    let (blo, bhi) = boundary.bounds(motion, h);
    !(blo.cmpgt(hi).any() || bhi.cmplt(lo).any())
}

/// Advances a free body's predicted motion by one step of `dt` under the fluid's `force` and
/// `gravity` (semi-implicit Euler, [`MassProperties::integrate`], as rapier integrates), then
/// stops it where a rigid-body engine would: at the walls of the box `walls` and out of the
/// fixed or driven bodies `fixed` (each a boundary and its pose; [`contact`]'s clamps).
/// `points` are the body's boundary samples in its frame.
#[allow(clippy::too_many_arguments)]
pub fn predict_free_body(
    motion: &mut BodyMotion,
    props: &MassProperties,
    force: BodyForce,
    gravity: Vec3,
    dt: f32,
    points: &[Vec3],
    walls: Option<(Vec3, Vec3)>,
    fixed: &[(impl AsRef<RigidBoundary>, BodyMotion)],
) {
    props.integrate(motion, force, gravity, dt);
    if motion.is_still() {
        return;
    }
    let step = motion.linear_velocity * dt;
    if let Some((lo, hi)) = walls {
        contact::clamp_to_box(motion, points, lo, hi);
    }
    for (other, pose) in fixed {
        contact::clamp_out_of(motion, points, step, other.as_ref(), pose);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::FluidParams;
    use crate::sph::fields::FieldKind;
    use glam::Vec3;

    fn tank(params: FluidParams) -> Fluid {
        Fluid::block(params, Vec3::ZERO, Vec3::splat(0.1), Vec3::ZERO).expect("a valid tank")
    }

    /// A fixed-step world takes its smallest dt and cuts a frame into whole steps, carrying
    /// less than half a step over; an adaptive one ends each frame on a step.
    #[test]
    fn a_frame_is_cut_into_the_common_steps() {
        let mut a = FluidParams::water();
        a.cfl = None;
        a.dt = 0.002;
        let mut b = a.clone();
        b.dt = 0.001;
        let (fa, fb) = (tank(a.clone()), tank(b));
        let step = CommonStep::of([&fa, &fb], &[]);
        assert!(!step.adaptive, "neither fluid has a cfl");
        assert_eq!(step.dt, 0.001, "the smaller fluid dt bounds the world");
        // A 1/60 s frame: 16 steps of 1 ms and 0.67 ms carried over.
        let mut remaining = 1.0 / 60.0;
        let mut steps = 0;
        while let Some(dt) = step.fit(remaining) {
            remaining -= dt as f64;
            steps += 1;
        }
        assert_eq!(steps, 17, "16.67 steps of 1 ms round to 17 (0.33 ms short)");
        assert!(
            (remaining + 0.000_333).abs() < 1e-6,
            "the frame is overrun by a third of a step, got {remaining} s"
        );

        let mut c = a;
        c.cfl = Some(0.4);
        c.dt = 0.005;
        let fc = tank(c);
        let step = CommonStep::of([&fc], &[]);
        assert!(step.adaptive);
        let mut remaining = 1.0 / 60.0;
        let mut dts = Vec::new();
        while let Some(dt) = step.fit(remaining) {
            remaining -= dt as f64;
            dts.push(dt);
        }
        assert!(
            remaining.abs() < 1e-6,
            "an adaptive frame ends on a step, {remaining} s left"
        );
        let n = (1.0 / 60.0 / step.dt as f64).ceil() as usize;
        assert_eq!(dts.len(), n, "⌈frame / dt⌉ equal steps");
        assert!(
            dts.iter().all(|&dt| dt <= step.dt),
            "no step is longer than the bound {}: {dts:?}",
            step.dt
        );
    }

    /// A field acting at a fluid's time bounds its step; outside its window, or invalid, it
    /// does not.
    #[test]
    fn the_fields_acting_at_a_fluids_time_bound_its_step() {
        let mut p = FluidParams::water();
        p.cfl = Some(0.4);
        p.dt = 0.01;
        let fluid = tank(p);
        let calm = CommonStep::of([&fluid], &[]);
        let field = ForceField {
            kind: FieldKind::Directional { direction: Vec3::Y },
            position: Vec3::splat(0.05),
            radius: 0.2,
            strength: 1.0e4 * 9.81,
        };
        let on = TimedField::always(field);
        let later = TimedField {
            start: 1.0,
            ..on.clone()
        };
        let broken = TimedField::always(ForceField {
            radius: 0.0,
            ..field
        });
        let pushed = CommonStep::of([&fluid], std::slice::from_ref(&on));
        // dt ≤ 0.25 √(h / a) (Monaghan 1992, eq. 4.12) with a up to 10⁴ g, falling off
        // linearly from the centre: at least half of it inside the tank.
        let bound = 0.25 * (fluid.kernels().h / field.strength).sqrt();
        assert!(
            pushed.dt >= bound * 0.999 && pushed.dt <= bound * 2f32.sqrt(),
            "a field of 10⁴ g bounds the step by {bound} s, got {} (calm {})",
            pushed.dt,
            calm.dt
        );
        assert_eq!(CommonStep::of([&fluid], &[later]).dt, calm.dt, "not yet on");
        assert_eq!(CommonStep::of([&fluid], &[broken]).dt, calm.dt, "invalid");
    }

    /// A ball dropped onto the floor of its box falls as gravity has it until it touches, and
    /// then rests on it: its lowest sample at the floor, its velocity into the floor gone.
    #[test]
    fn a_predicted_free_body_falls_and_stops_on_the_floor() {
        use crate::sph::rigid::FreeBody;
        use crate::sph::{RigidBoundary, Shape};
        let params = FluidParams::water();
        let shape = Shape::Ball { radius: 0.05 };
        let rb = RigidBoundary::new(shape.clone(), &params).expect("a ball");
        let body = FreeBody::uniform(&shape, 500.0, Vec3::new(0.2, 0.2, 0.2)).expect("a ball");
        let props = body.mass_properties();
        let mut m = body.motion;
        let walls = Some((Vec3::ZERO, Vec3::splat(0.4)));
        let (g, dt) = (Vec3::new(0.0, -9.81, 0.0), 0.001);
        let none: &[(std::sync::Arc<RigidBoundary>, BodyMotion)] = &[];
        let lowest = |m: &BodyMotion| {
            rb.points()
                .iter()
                .map(|p| (m.translation + m.rotation * *p).y)
                .fold(f32::INFINITY, f32::min)
        };
        let fall = |m: &mut BodyMotion, steps: usize| {
            for _ in 0..steps {
                predict_free_body(
                    m,
                    &props,
                    BodyForce::default(),
                    g,
                    dt,
                    rb.points(),
                    walls,
                    none,
                );
            }
        };
        // Free fall for 0.1 s: semi-implicit Euler puts it at y0 − g dt² n(n+1)/2.
        fall(&mut m, 100);
        let fallen = 9.81 * dt * dt * (100.0 * 101.0) / 2.0;
        assert!(
            (m.translation.y - (0.2 - fallen)).abs() < 1e-4,
            "after 0.1 s of free fall the ball is at {} m, expected {}",
            m.translation.y,
            0.2 - fallen
        );
        fall(&mut m, 400);
        assert!(
            lowest(&m).abs() < 1e-4,
            "the ball rests on the floor: its lowest sample at {} m",
            lowest(&m)
        );
        assert!(
            m.linear_velocity.y.abs() <= 9.81 * dt + 1e-6,
            "no more than one step of gravity's speed into the floor, got {} m/s",
            m.linear_velocity.y
        );
    }

    /// A body is within a fluid's reach when its samples come within h of where the particles
    /// are or will be after the step; farther, it is left out.
    #[test]
    fn bodies_beyond_the_fluids_reach_are_left_out() {
        use crate::sph::{RigidBoundary, Shape};
        let params = FluidParams::water();
        let fluid = tank(params.clone());
        let h = fluid.kernels().h;
        let rb = RigidBoundary::new(Shape::Ball { radius: 0.02 }, &params).expect("a ball");
        let r = reach(&fluid, params.dt);
        let at = |x: f32| BodyMotion::at_rest(Vec3::new(x, 0.05, 0.05), glam::Quat::IDENTITY);
        // The block's particles end half a spacing inside x = 0.1.
        let edge = r.1.x;
        assert!(
            within_reach(&rb, &at(edge + 0.02 + 0.5 * h), r, h),
            "a ball half h beyond the particles takes part"
        );
        assert!(
            !within_reach(&rb, &at(edge + 0.02 + 1.5 * h), r, h),
            "a ball 1.5 h beyond the particles is left out"
        );
    }
}
