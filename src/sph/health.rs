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
}

impl WarningKind {
    /// A short name (`"non_finite"`, `"density_error"`, `"courant"`, `"dt_min"`,
    /// `"not_converged"`).
    pub fn name(&self) -> &'static str {
        match self {
            WarningKind::NonFinite => "non_finite",
            WarningKind::DensityError => "density_error",
            WarningKind::Courant => "courant",
            WarningKind::DtAtMinimum => "dt_min",
            WarningKind::NotConverged => "not_converged",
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

/// The first warning of each kind and how often each recurred.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HealthMonitor {
    first: Vec<(Warning, u64)>,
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
}
