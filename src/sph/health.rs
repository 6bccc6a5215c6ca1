//! Blow-up detection: a run that goes unstable says so instead of printing numbers that look
//! fine. [`check`] looks at a fluid after a step and returns what is wrong; a
//! [`HealthMonitor`] keeps the first warning of each kind and counts the repeats, for a
//! summary at the end of a run.

use super::diagnostics::FluidStats;
use super::pressure::SolveStats;
use super::timestep::DtChoice;
use std::fmt;

/// The mean compression, max(ρ − ρ0, 0)/ρ0, above which a fluid counts as blown up, per
/// cent. The explicit methods compress a resting tank by 1-2 % with their defaults; mean
/// density errors of 600-4000 % are what dt × 10 or k × 1000 give. Compression, not |ρ − ρ0|:
/// a small block's free-surface deficit alone is a 25 % mean error at rest.
pub const DENSITY_ERROR_LIMIT_PCT: f64 = 20.0;
/// How far the mechanical energy of a fluid that nothing does work on may rise above the
/// lowest it has been, as a fraction of `M g h` (the energy of lifting the whole fluid by one
/// smoothing radius; `g` at least 1 m/s²). Viscosity only ever removes energy; a solve that
/// adds it is unstable. Measured on a 2744-particle resting tank over 3 s: every solver's
/// calm settings (Müller, Tait, DFSPH at 0.1 %, PBF at 4 iterations) rebound from the
/// released lattice by up to 0.09 M g h (elastic energy given back); DFSPH at 0.5 % tolerances
/// blows up and gains 2.2 M g h (rms speed 0.8 m/s).
pub const ENERGY_GROWTH_LIMIT: f64 = 0.5;

/// The Courant number `v_max dt / h` above which particles jump through their neighbours.
pub const COURANT_LIMIT: f64 = 1.0;

/// What kind of trouble.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum WarningKind {
    /// Positions, velocities or densities are NaN or infinite.
    NonFinite,
    /// The mean compression is above [`DENSITY_ERROR_LIMIT_PCT`]: the pressure no longer
    /// holds the fluid.
    DensityError,
    /// The fastest particle moves more than [`COURANT_LIMIT`] smoothing radii per step.
    Courant,
    /// The adaptive step wanted less than `dt_min`.
    DtAtMinimum,
    /// An implicit solve stopped at its iteration limit above its tolerance.
    NotConverged,
    /// The mechanical energy of a fluid nothing does work on rose by more than
    /// [`ENERGY_GROWTH_LIMIT`] (see [`EnergyWatch`]).
    EnergyGrowth,
}

impl WarningKind {
    /// A short name (`"non_finite"`, `"density_error"`, `"courant"`, `"dt_min"`,
    /// `"not_converged"`, `"energy_growth"`).
    pub fn name(&self) -> &'static str {
        match self {
            WarningKind::NonFinite => "non_finite",
            WarningKind::DensityError => "density_error",
            WarningKind::Courant => "courant",
            WarningKind::DtAtMinimum => "dt_min",
            WarningKind::NotConverged => "not_converged",
            WarningKind::EnergyGrowth => "energy_growth",
        }
    }
}

/// One problem, when it was first seen.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// What kind.
    pub kind: WarningKind,
    /// Simulated time in seconds.
    pub time: f64,
    /// What was measured and what to do about it.
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "t = {:.3} s: {}", self.time, self.message)
    }
}

/// What [`check`] looks at.
#[derive(Clone, Copy, Debug)]
pub struct HealthInput<'a> {
    /// The fluid's measured state.
    pub stats: &'a FluidStats,
    /// The step just taken, in seconds.
    pub dt: f32,
    /// The smoothing radius h in metres.
    pub h: f32,
    /// The step controller's choice (`None`: fixed dt).
    pub choice: Option<DtChoice>,
    /// The last implicit solve.
    pub solve: &'a SolveStats,
    /// Simulated time in seconds.
    pub time: f64,
}

/// The problems of one fluid after a step (empty: healthy).
pub fn check(input: &HealthInput) -> Vec<Warning> {
    let mut out = Vec::new();
    let s = input.stats;
    let mut warn = |kind, message: String| {
        out.push(Warning {
            kind,
            time: input.time,
            message,
        })
    };
    if s.nan_count > 0 {
        warn(
            WarningKind::NonFinite,
            format!(
                "unstable: {} of {} particles have a non-finite position, velocity or density",
                s.nan_count, s.particles
            ),
        );
    }
    if s.compression_mean_pct > DENSITY_ERROR_LIMIT_PCT {
        warn(
            WarningKind::DensityError,
            format!(
                "unstable: mean compression {:.0} % (density error max {:.0} %), above \
                 {DENSITY_ERROR_LIMIT_PCT} %: the pressure does not hold the fluid; lower \
                 solver.dt or set solver.cfl",
                s.compression_mean_pct, s.density_error_max_pct
            ),
        );
    }
    let courant = s.max_speed * input.dt as f64 / input.h as f64;
    if courant > COURANT_LIMIT {
        warn(
            WarningKind::Courant,
            format!(
                "unstable: the fastest particle ({:.2} m/s) moves {courant:.2} h per step of {:.2} ms \
                 (above {COURANT_LIMIT}); lower solver.dt or set solver.cfl",
                s.max_speed,
                input.dt * 1e3
            ),
        );
    }
    if let Some(c) = input.choice
        && c.limit == "min"
    {
        warn(
            WarningKind::DtAtMinimum,
            format!(
                "the stability criteria want dt = {:.3e} s, below solver.dt_min = {:.3e} s: \
                 the step is too long for this stiffness or speed",
                c.wanted, c.dt
            ),
        );
    }
    if input.solve.hit_iteration_limit {
        warn(
            WarningKind::NotConverged,
            format!(
                "the pressure solve stopped at its iteration limit (density residual {:.3} %, \
                 divergence {:.3} %)",
                input.solve.density_residual_pct, input.solve.divergence_residual_pct
            ),
        );
    }
    out
}

/// Energy-growth detection for one fluid: the lowest mechanical energy (kinetic +
/// gravitational) seen while nothing did work on the fluid, and a warning when it rises more
/// than [`ENERGY_GROWTH_LIMIT`] × `M g h` above it. Whatever can do work (force fields, rigid
/// bodies, other fluids, particles added or removed) makes a step "open" and restarts the
/// watch.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyWatch {
    lowest: Option<f64>,
    particles: usize,
}

impl EnergyWatch {
    /// Looks at the fluid after a step: `closed` says nothing did work on it during the step,
    /// `mass` is its total mass (kg), `gravity` |g| (m/s²), `h` its smoothing radius (m),
    /// `time` the simulated time (s).
    pub fn update(
        &mut self,
        stats: &FluidStats,
        closed: bool,
        mass: f64,
        gravity: f64,
        h: f64,
        time: f64,
    ) -> Option<Warning> {
        let e = stats.mechanical_energy();
        if !closed || stats.particles != self.particles || !e.is_finite() {
            *self = Self {
                lowest: e.is_finite().then_some(e),
                particles: stats.particles,
            };
            return None;
        }
        let lowest = self.lowest.map_or(e, |l| l.min(e));
        self.lowest = Some(lowest);
        let scale = mass * gravity.max(1.0) * h;
        let rise = e - lowest;
        (scale > 0.0 && rise > ENERGY_GROWTH_LIMIT * scale).then(|| Warning {
            kind: WarningKind::EnergyGrowth,
            time,
            message: format!(
                "unstable: the fluid's mechanical energy rose by {rise:.3} J ({:.2} M g h,                  above {ENERGY_GROWTH_LIMIT}) with nothing doing work on it: the solver adds                  energy; tighten its tolerance, lower solver.dt or set solver.cfl",
                rise / scale
            ),
        })
    }
}

/// The first warning of each kind and how often each recurred.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HealthMonitor {
    first: Vec<(Warning, u64)>,
    energy: EnergyWatch,
}

impl HealthMonitor {
    /// Records `warnings`; returns those of a kind not seen before (to print now).
    pub fn record(&mut self, warnings: Vec<Warning>) -> Vec<Warning> {
        let mut new = Vec::new();
        for w in warnings {
            if let Some((_, n)) = self.first.iter_mut().find(|(f, _)| f.kind == w.kind) {
                *n += 1;
            } else {
                new.push(w.clone());
                self.first.push((w, 1));
            }
        }
        new
    }

    /// The monitor's [`EnergyWatch`] (a monitor watches the energy of one fluid): feed it
    /// with [`EnergyWatch::update`] and pass what it finds to [`HealthMonitor::record`], or
    /// use [`HealthMonitor::record_energy`].
    pub fn energy_watch(&mut self) -> &mut EnergyWatch {
        &mut self.energy
    }

    /// [`EnergyWatch::update`] on the monitor's watch, recorded; returns the warning if new.
    pub fn record_energy(
        &mut self,
        stats: &FluidStats,
        closed: bool,
        mass: f64,
        gravity: f64,
        h: f64,
        time: f64,
    ) -> Vec<Warning> {
        let found = self
            .energy
            .update(stats, closed, mass, gravity, h, time)
            .into_iter()
            .collect();
        self.record(found)
    }

    /// The first warning of each kind, in the order seen, with how many checks found it.
    pub fn warnings(&self) -> &[(Warning, u64)] {
        &self.first
    }

    /// Whether any check found a problem.
    pub fn is_healthy(&self) -> bool {
        self.first.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blown_up_states_are_named_and_counted_once() {
        let stats = FluidStats {
            particles: 100,
            density_error_mean_pct: 600.0,
            compression_mean_pct: 590.0,
            density_error_max_pct: 4000.0,
            max_speed: 50.0,
            nan_count: 3,
            ..Default::default()
        };
        let solve = SolveStats::default();
        let input = HealthInput {
            stats: &stats,
            dt: 0.01,
            h: 0.04,
            choice: None,
            solve: &solve,
            time: 0.5,
        };
        let w = check(&input);
        let kinds: Vec<_> = w.iter().map(|w| w.kind).collect();
        assert_eq!(
            kinds,
            vec![
                WarningKind::NonFinite,
                WarningKind::DensityError,
                WarningKind::Courant
            ]
        );
        assert!(w[2].message.contains("12.50 h"), "{}", w[2].message);
        let mut m = HealthMonitor::default();
        assert_eq!(m.record(w.clone()).len(), 3);
        assert_eq!(m.record(w).len(), 0, "repeats are counted, not printed");
        assert_eq!(m.warnings()[0].1, 2);
        // A small block at rest: a large mean error from its free surface, no compression.
        let calm = FluidStats {
            particles: 100,
            density_error_mean_pct: 25.0,
            compression_mean_pct: 0.5,
            max_speed: 1.0,
            ..Default::default()
        };
        let input = HealthInput {
            stats: &calm,
            ..input
        };
        assert!(check(&input).is_empty(), "a calm fluid raises nothing");
    }

    #[test]
    fn energy_that_rises_in_a_closed_fluid_is_named_and_open_steps_restart_the_watch() {
        let at = |ke: f64, pe: f64, particles: usize| FluidStats {
            particles,
            kinetic_energy: ke,
            potential_energy: pe,
            ..Default::default()
        };
        // 10 kg, g = 10, h = 0.05: M g h = 5 J, the limit 2.5 J.
        let mut w = EnergyWatch::default();
        let mut step = |s: FluidStats, closed: bool| w.update(&s, closed, 10.0, 10.0, 0.05, 1.0);
        assert!(step(at(0.0, 30.0, 100), true).is_none());
        assert!(
            step(at(2.0, 27.0, 100), true).is_none(),
            "falling loses energy"
        );
        assert!(
            step(at(2.0, 28.9, 100), true).is_none(),
            "1.9 J above the lowest, 29 J"
        );
        let warn = step(at(3.6, 28.0, 100), true).expect("2.6 J above the lowest");
        assert_eq!(warn.kind, WarningKind::EnergyGrowth);
        assert!(warn.message.contains("2.600 J"), "{}", warn.message);
        // A force field did work: the watch restarts from there.
        assert!(step(at(9.0, 29.0, 100), false).is_none());
        assert!(
            step(at(10.0, 29.0, 100), true).is_none(),
            "1 J above the new lowest"
        );
        // Particles added: restart too.
        assert!(step(at(20.0, 29.0, 120), true).is_none());
        assert!(step(at(23.0, 29.0, 120), true).is_some());
    }
}
