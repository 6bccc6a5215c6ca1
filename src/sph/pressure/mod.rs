//! Pressure solvers: the rungs of the speed-versus-accuracy ladder, behind one seam.
//!
//! Every method shares the kernels, the neighbour grid, the boundaries (box walls and rigid
//! bodies, [`super::boundary`] and [`super::rigid`]) and the non-pressure forces (viscosity,
//! surface tension, [`super::forces`]); they differ only in how the pressure is found:
//!
//! | method | paper | pressure | time step |
//! |---|---|---|---|
//! | [`PressureMethod::Muller2003`] | Müller, Charypar & Gross 2003 | ideal gas, `k (ρ − ρ0)` (eq. 12) | sound speed `√(k/2)` |
//! | [`PressureMethod::Tait`] | Becker & Teschner 2007 | Tait, `B ((ρ/ρ0)⁷ − 1)` | sound speed `c` |
//! | [`PressureMethod::Dfsph`] | Bender & Koschier 2015/2017 | implicit: divergence-free and constant-density solves | fluid speed only |
//! | [`PressureMethod::Pbf`] | Macklin & Müller 2013 | implicit: density constraints on positions, fixed iterations | fluid speed only |
//!
//! The explicit methods ([`eos`]) compute the pressure from the density and apply it in the
//! fused force pass of [`super::forces`]; DFSPH ([`dfsph`]) solves for it after the
//! non-pressure forces, iterating until the predicted density error is below its tolerance;
//! PBF ([`pbf`]) corrects the predicted positions a fixed number of times, whatever error is
//! left (cheap and always stable, accurate only with enough iterations).
//!
//! **Pressure in the output.** [`super::ParticleSet::pressure`] is the physical pressure for
//! every method: at rest it equals `ρ0 g d` at depth `d`. Eq. 10's symmetric form
//! `−Σ m (p_i + p_j)/(2ρ_j) ∇W` yields `½ ∇p / ρ` in the bulk (the `p_i` half sums to zero
//! there), so the explicit methods put twice the physical pressure into it: for Müller's
//! method the state equation's `k (ρ − ρ0)` is what the force sees and `½ k (ρ − ρ0)` is the
//! pressure it applies, which is what is stored. One more factor: on the particle lattice at
//! h = 2 spacings the spiky-gradient sums recover a pressure gradient only to
//! [`super::fluid::lattice_gradient_factor`] (≈ 0.9), so the stored pressure is the computed
//! one times that factor, the pressure whose gradient the force applied (a resting tank then
//! reads `ρ0 g d`, in the time mean: within 5 % for Müller's method and DFSPH, 15 % for Tait's,
//! whose slosh rings longest; tested).

pub mod dfsph;
pub mod eos;
pub mod pbf;

pub use dfsph::DfsphState;
pub use pbf::PbfState;

use super::boundary::WallTerms;
use super::grid::NeighbourGrid;
use super::kernel::Kernels;
use super::particles::ParticleSet;
use super::pass::FluidNeighbour;
use super::validate::{ParamError, positive};
use glam::Vec3;
use std::any::Any;

/// What one step's solves did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveStats {
    /// Iterations of the constant-density solve (0 for explicit methods).
    pub density_iterations: u32,
    /// Iterations of the divergence-free solve.
    pub divergence_iterations: u32,
    /// The mean predicted compression when the density solve stopped, per cent of ρ0.
    pub density_residual_pct: f32,
    /// The mean compression rate × dt when the divergence solve stopped, per cent of ρ0.
    pub divergence_residual_pct: f32,
    /// Whether a solve stopped at its iteration limit before reaching its tolerance.
    pub hit_iteration_limit: bool,
}

/// What an implicit pressure solve reads of the step: one input for every solver.
#[derive(Clone, Copy, Debug)]
pub struct SolveInput<'a> {
    /// The fluid's neighbour grid (lists and positions of this step).
    pub grid: &'a NeighbourGrid,
    /// Kernels of the fluid.
    pub kernels: &'a Kernels,
    /// Particle mass in kg.
    pub mass: f32,
    /// ρ0 in kg/m³.
    pub rest_density: f32,
    /// The particle spacing in metres (the lattice the solvers' rest sums are taken on).
    pub spacing: f32,
    /// The wall terms of the density pass (box and bodies).
    pub walls: &'a [WallTerms],
    /// The other fluids of the world, as moving boundaries.
    pub others: &'a [FluidNeighbour<'a>],
    /// Run on rayon's pool.
    pub parallel: bool,
}

/// What an implicit solver keeps from one step to the next, in the fluid's cell order: the
/// one solver slot of [`crate::sph::Solver`] holds the state of the fluid's solver.
pub trait SolverState: Any + Send + Sync + std::fmt::Debug {
    /// Follows the fluid to `n` particles, reordered by `order` (new index k holds old
    /// particle `order[k]`) if the cell sort moved them.
    fn follow(&mut self, n: usize, order: Option<&[u32]>);
    /// A copy of this state.
    fn clone_box(&self) -> Box<dyn SolverState>;
}

impl Clone for Box<dyn SolverState> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// An implicit pressure solver, implemented by its knob type ([`DfsphParams`], [`PbfParams`]).
/// Gravity, the force fields and the non-pressure forces predict the velocities at `t + dt`;
/// the solve corrects them. [`crate::sph::Solver::pressure`] runs the solver and does what
/// every implicit method shares: the prediction, the step's acceleration, the physical
/// pressure `p = κ ρ²` of what the solve applied and the rigid bodies' reaction to it.
pub trait ImplicitSolver {
    /// What the solver keeps between steps.
    type State: SolverState + Default;

    /// Runs before the prediction, on the velocities at `t`: DFSPH's divergence-free solve.
    /// Does nothing by default.
    fn before_prediction(
        &self,
        _state: &mut Self::State,
        _input: &SolveInput,
        _particles: &mut ParticleSet,
        _dt: f32,
        _stats: &mut SolveStats,
    ) {
    }

    /// Corrects the predicted `velocity` (at `t + dt`) so that the density stays at ρ0;
    /// `density` is the density pass's.
    fn solve(
        &self,
        state: &mut Self::State,
        input: &SolveInput,
        density: &[f32],
        velocity: &mut [Vec3],
        dt: f32,
        stats: &mut SolveStats,
    );

    /// `κ_i = p_i / ρ_i²` of the pressure the last solve applied to particle `i`, in
    /// m⁵/(kg s²).
    fn kappa(&self, state: &Self::State, input: &SolveInput, dt: f32, i: usize) -> f32;
}

/// The state of solver `S` in `slot`, made anew if the slot holds another solver's or none.
pub fn state_in<S: ImplicitSolver>(slot: &mut Option<Box<dyn SolverState>>) -> &mut S::State {
    let fits = slot
        .as_deref()
        .is_some_and(|s| (s as &dyn Any).is::<S::State>());
    if !fits {
        *slot = Some(Box::new(S::State::default()));
    }
    let state: &mut dyn Any = slot.as_deref_mut().expect("filled above");
    state.downcast_mut().expect("of this solver")
}

/// Knobs of [`PressureMethod::Tait`] (Becker & Teschner 2007, "Weakly compressible SPH for
/// free surface flows", eq. 7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaitParams {
    /// Speed of sound c in m/s; `B = ρ0 c² / 7`. Default 30: ten times the fastest flow of a
    /// 45 cm dam break (√(2 g H) ≈ 3 m/s), so the density varies by about (v/c)² = 1 %.
    pub speed_of_sound: f32,
}

impl Default for TaitParams {
    fn default() -> Self {
        Self {
            speed_of_sound: 30.0,
        }
    }
}

/// The loosest tolerance DFSPH accepts, per cent (see [`PressureMethod::validate`]).
pub const MAX_TOLERANCE_PCT: f32 = 0.5;

/// Knobs of [`PressureMethod::Dfsph`] (Bender & Koschier 2017, "Divergence-free SPH for
/// incompressible and viscous fluids", IEEE TVCG 23(3), algorithms 2 and 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DfsphParams {
    /// The constant-density solve stops when the mean predicted compression
    /// `max(ρ* − ρ0, 0) / ρ0` is below this, in per cent. Default 0.1 (Bender & Koschier use
    /// 0.01-0.1 %); at most [`MAX_TOLERANCE_PCT`].
    pub density_tolerance_pct: f32,
    /// The divergence-free solve stops when the mean compression rate times dt,
    /// `max(Dρ/Dt, 0) dt / ρ0`, is below this, in per cent. Default 0.1; at most
    /// [`MAX_TOLERANCE_PCT`].
    pub divergence_tolerance_pct: f32,
    /// Run the divergence-free solve (it keeps large steps stable). Default true.
    pub divergence: bool,
    /// The most iterations of each solve. Default 100. A solve that stops here reports it.
    pub max_iterations: u32,
    /// The fraction of the last step's κ that starts the constant-density solve, in [0, 1]
    /// (Bender & Koschier 2017, section 4.3, warm start). Default 0.5: 1 overshoots (the
    /// clamped solve cannot pull the expanded particles back) and stalls at the iteration
    /// limit, 0 starts every solve cold.
    pub warm_start: f32,
    /// The fluid pairs' kernel gradient in both solves. Default [`DfsphGradient::Spiky`].
    pub gradient: DfsphGradient,
}

impl Default for DfsphParams {
    fn default() -> Self {
        Self {
            density_tolerance_pct: 0.1,
            divergence_tolerance_pct: 0.1,
            divergence: true,
            max_iterations: 100,
            warm_start: 0.5,
            gradient: DfsphGradient::default(),
        }
    }
}

/// The kernel gradient `∇W_ij` of fluid pairs in DFSPH's solves (their prediction of the
/// density change, α and the pressure force alike). Measured in
/// docs/journal/2026-12-13-benchmarks.md ("DFSPH's pair gradient", "Buoyancy").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DfsphGradient {
    /// The spiky gradient (Müller et al. 2003, eq. 21) throughout. The default: the mean
    /// compression follows the tolerance down, curved free bodies give the fluid their solid
    /// (so small balls float by Archimedes), and a dam break's surge front keeps the
    /// experiment's pace; it takes more iterations than poly6's and leaves a resting tank
    /// more restless.
    #[default]
    Spiky,
    /// Poly6's gradient (eq. 20's: the kernel of the density the solve corrects) beyond its
    /// peak at h/√5, rising like spiky's inside it. The prediction agrees with the density
    /// where the neighbours are: fewer iterations and a calmer tank, but pairs closer than
    /// the peak, where it departs from poly6's, leave a compression the solve does not see;
    /// curved bodies keep their samples, and a dam break's front runs ahead of the
    /// experiment's.
    Poly6,
}

/// Knobs of [`PressureMethod::Pbf`] (Macklin & Müller 2013, "Position based fluids", ACM
/// TOG 32(4)). ε and k are relative to the rest state's constraint gradient (see [`pbf`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PbfParams {
    /// Jacobi iterations per step (algorithm 1's solverIterations). Default 4, the paper's
    /// real-time setting ("2-4 iterations").
    pub iterations: u32,
    /// Constraint-force mixing ε (eq. 11), as a fraction of the rest state's
    /// `Σ_k |∇_k C_i|²`: softens the constraint and damps the Jacobi iteration's overshoot.
    /// Default 0.1.
    pub relaxation: f32,
    /// Artificial-pressure strength k (eq. 13, the tensile-instability term), as the
    /// compression it corrects at distance Δq. Default 0.1 (the paper's k = 0.1); 0 turns it
    /// off.
    pub tensile_k: f32,
    /// Δq of eq. 13 as a fraction of h, in (0, 1). Default 0.2 (the paper: 0.1-0.3 h).
    pub tensile_dq: f32,
    /// XSPH viscosity c (eq. 17), the fraction of each particle's velocity relative to its
    /// neighbourhood's removed per step, in [0, 1]. Default 0.05: at the default's long steps
    /// and few iterations the unconverged projections keep a resting tank jittering at 0 and
    /// 0.01, and 0.05 settles it as DFSPH settles. The paper's c = 0.01 is for its
    /// unnormalised sum.
    pub xsph: f32,
}

impl Default for PbfParams {
    fn default() -> Self {
        Self {
            iterations: 4,
            relaxation: 0.1,
            tensile_k: 0.1,
            tensile_dq: 0.2,
            xsph: 0.05,
        }
    }
}

/// Which pressure solver a fluid uses, with its knobs. See the module documentation.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum PressureMethod {
    /// The paper's ideal-gas pressure (eq. 12) with the gas constant
    /// [`super::FluidParams::gas_constant`]; explicit, needs dt ≈ 1 ms at 2 cm.
    #[default]
    Muller2003,
    /// Tait's equation of state (weakly compressible SPH); explicit.
    Tait(TaitParams),
    /// Divergence-free SPH; implicit (iterative), large time steps.
    Dfsph(DfsphParams),
    /// Position-based fluids; implicit, a fixed number of iterations, large time steps.
    Pbf(PbfParams),
}

impl PressureMethod {
    /// The method's name as in scene files (`solver.method`).
    pub fn name(&self) -> &'static str {
        match self {
            PressureMethod::Muller2003 => "Muller2003",
            PressureMethod::Tait(_) => "Tait",
            PressureMethod::Dfsph(_) => "Dfsph",
            PressureMethod::Pbf(_) => "Pbf",
        }
    }

    /// The knobs in a few words, for panels and logs (`gas_constant` is the fluid's, given).
    pub fn knobs(&self, gas_constant: f32) -> String {
        match self {
            PressureMethod::Muller2003 => format!("k = {gas_constant} m²/s²"),
            PressureMethod::Tait(t) => format!("c = {} m/s", t.speed_of_sound),
            PressureMethod::Dfsph(d) => format!(
                "tolerance {} %, divergence {}{}",
                d.density_tolerance_pct,
                if d.divergence {
                    format!("{} %", d.divergence_tolerance_pct)
                } else {
                    "off".into()
                },
                match d.gradient {
                    DfsphGradient::Spiky => "",
                    DfsphGradient::Poly6 => ", poly6 gradient",
                }
            ),
            PressureMethod::Pbf(b) => format!(
                "{} iterations, ε {}, k {}, XSPH {}",
                b.iterations, b.relaxation, b.tensile_k, b.xsph
            ),
        }
    }

    /// Whether the pressure is found by an iterative solve (after the non-pressure forces)
    /// rather than from a state equation in the force pass.
    pub fn is_implicit(&self) -> bool {
        matches!(self, PressureMethod::Dfsph(_) | PressureMethod::Pbf(_))
    }

    /// Checks the knobs; the error names `method.knob`.
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            PressureMethod::Muller2003 => Ok(()),
            PressureMethod::Tait(t) => positive("tait.speed_of_sound", t.speed_of_sound, "m/s"),
            PressureMethod::Dfsph(d) => {
                positive(
                    "dfsph.density_tolerance_pct",
                    d.density_tolerance_pct,
                    "per cent",
                )?;
                positive(
                    "dfsph.divergence_tolerance_pct",
                    d.divergence_tolerance_pct,
                    "per cent",
                )?;
                for (field, v) in [
                    ("dfsph.density_tolerance_pct", d.density_tolerance_pct),
                    ("dfsph.divergence_tolerance_pct", d.divergence_tolerance_pct),
                ] {
                    if v > MAX_TOLERANCE_PCT {
                        return Err(ParamError {
                            field,
                            value: v.to_string(),
                            expected: format!(
                                "at most {MAX_TOLERANCE_PCT} %: looser solves stop after one \
                                 unrelaxed Jacobi iteration, which overshoots and blows the \
                                 fluid apart"
                            ),
                        });
                    }
                }
                if !(0.0..=1.0).contains(&d.warm_start) {
                    return Err(ParamError {
                        field: "dfsph.warm_start",
                        value: d.warm_start.to_string(),
                        expected: "a fraction in [0, 1]".into(),
                    });
                }
                if d.max_iterations == 0 || d.max_iterations > 10_000 {
                    return Err(ParamError {
                        field: "dfsph.max_iterations",
                        value: d.max_iterations.to_string(),
                        expected: "1 to 10000 iterations".into(),
                    });
                }
                Ok(())
            }
            PressureMethod::Pbf(b) => {
                if b.iterations == 0 || b.iterations > 1000 {
                    return Err(ParamError {
                        field: "pbf.iterations",
                        value: b.iterations.to_string(),
                        expected: "1 to 1000 iterations".into(),
                    });
                }
                positive(
                    "pbf.relaxation",
                    b.relaxation,
                    "units of the rest state's S",
                )?;
                if !(b.tensile_k >= 0.0 && b.tensile_k <= 1.0) {
                    return Err(ParamError {
                        field: "pbf.tensile_k",
                        value: b.tensile_k.to_string(),
                        expected: "a strength in [0, 1] (0 turns the term off)".into(),
                    });
                }
                if !(b.xsph >= 0.0 && b.xsph <= 1.0) {
                    return Err(ParamError {
                        field: "pbf.xsph",
                        value: b.xsph.to_string(),
                        expected: "a fraction in [0, 1] (0 turns XSPH off)".into(),
                    });
                }
                if !(b.tensile_dq > 0.0 && b.tensile_dq < 1.0) {
                    return Err(ParamError {
                        field: "pbf.tensile_dq",
                        value: b.tensile_dq.to_string(),
                        expected: "a fraction of h in (0, 1)".into(),
                    });
                }
                Ok(())
            }
        }
    }
}
