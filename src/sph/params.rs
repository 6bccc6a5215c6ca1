//! Physical and numerical parameters of one fluid, validated on construction.
//!
//! The defaults describe water at a resolution that runs interactively (2 cm particles) and is
//! stable out of the box; each default says where it comes from. Invalid values are reported as
//! a [`ParamError`] naming the field, never a panic.

pub use super::grid::CellOrdering;
use super::pressure::PressureMethod;
pub use super::validate::ParamError;
use super::validate::{non_negative, positive};
use glam::Vec3;

/// Which surface-tension force acts when `models.surface_tension` is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TensionModel {
    /// Müller, Charypar & Gross 2003, eq. 19: `−σ ∇²c_S n/|n|` on each surface particle. Not a
    /// pair force: its sum over a drop does not vanish. The default (the paper's model).
    #[default]
    Muller2003,
    /// Akinci, Akinci & Teschner 2013: cohesion and curvature pair forces
    /// ([`super::tension`]);
    /// conserves momentum, and `γ` follows from σ
    /// ([`akinci_coefficient`](super::tension::akinci_coefficient)).
    Akinci2013,
}

impl TensionModel {
    /// The model's name as the scene files spell it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Muller2003 => "Muller2003",
            Self::Akinci2013 => "Akinci2013",
        }
    }
}

/// Which physical models act on a fluid. An off model's pass does not run at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Models {
    /// Pressure: the chosen [`PressureMethod`] (eq. 10 with eq. 12 for Müller's).
    pub pressure: bool,
    /// Viscosity force, eq. 14.
    pub viscosity: bool,
    /// Surface tension, [`FluidParams::tension_model`]'s (its colour field also marks surface
    /// particles).
    pub surface_tension: bool,
    /// Mark surface particles (|n| > l, section 4) even when surface tension is off.
    pub track_surface: bool,
    /// Uniform gravity.
    pub gravity: bool,
}

impl Default for Models {
    fn default() -> Self {
        Self {
            pressure: true,
            viscosity: true,
            surface_tension: true,
            track_surface: true,
            gravity: true,
        }
    }
}

impl Models {
    /// Whether any model needs the colour field (normal `n` and its Laplacian).
    pub fn needs_colour_field(&self) -> bool {
        self.surface_tension || self.track_surface
    }

    /// Whether any model needs densities (and so the neighbour search).
    pub fn needs_density(&self) -> bool {
        self.pressure || self.viscosity || self.needs_colour_field()
    }
}

/// The stages of a step that a fluid (or, by [`Stages::union`], some fluid of a world) needs;
/// a stage none needs does not run. The one place this is decided: the core's step and the
/// plugin's run conditions both read it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stages {
    /// The neighbour search and the density pass: pressure, viscosity or the colour field.
    pub density: bool,
    /// The pair-force pass (pressure, viscosity, surface tension, the colour field).
    pub forces: bool,
    /// The implicit pressure solve: an implicit method with pressure on.
    pub implicit: bool,
}

impl Stages {
    /// The stages a fluid with `params` needs.
    pub fn of(params: &FluidParams) -> Self {
        let m = &params.models;
        let density = m.needs_density();
        Self {
            density,
            forces: density,
            implicit: m.pressure && params.method.is_implicit(),
        }
    }

    /// The stages either needs.
    pub fn union(self, other: Self) -> Self {
        Self {
            density: self.density || other.density,
            forces: self.forces || other.forces,
            implicit: self.implicit || other.implicit,
        }
    }
}

/// Parameters of one fluid. Build with [`FluidParams::water`] and adjust fields, then
/// [`FluidParams::validate`] (the solver validates before it steps, too).
#[derive(Clone, Debug, PartialEq)]
pub struct FluidParams {
    /// Rest density ρ0 in kg/m³. Default 998.29: water at 20 °C (Kelager 2006, table 3.2).
    pub rest_density: f32,
    /// Initial particle spacing in metres; sets the particle mass. Default 0.02 m, a resolution
    /// at which 50k particles (a 6-litre dam break) step at interactive rates.
    pub spacing: f32,
    /// Smoothing radius h in metres; must exceed the spacing. Default 2 × spacing (≈33
    /// neighbours; the paper uses ≈20, at which the density estimate is noisier).
    pub smoothing_radius: f32,
    /// Gas constant k of eq. 12 in J/kg (= m²/s²). Default 400. Eq. 10 yields ½∇p/ρ in the
    /// bulk, so the fluid's sound speed is √(k/2) = 14 m/s (CFL c·dt/h = 0.35 at the default
    /// dt) and a column of height H compresses at its foot by 2gH/k: 2 % for 40 cm. Müller's
    /// real-time value (k = 3) compresses a tank by a third.
    pub gas_constant: f32,
    /// Dynamic viscosity μ of eq. 14 in Pa·s. Default 2.0: far above water's 10⁻³, as every
    /// particle method at this resolution needs (Kelager 2006 uses 3.5). Measured on a resting
    /// 8000-particle tank at k = 400: μ = 0.5 boils (rms speed 1.5 m/s after 3 s), μ = 1
    /// settles slowly (0.035 m/s), μ = 2 settles (0.013 m/s). Lower values splash more.
    pub viscosity: f32,
    /// Surface tension coefficient σ of eq. 19 in N/m. Default 0.0728: water against air.
    pub surface_tension: f32,
    /// Which force σ drives: Müller et al.'s eq. 19 (the default) or Akinci et al. 2013's
    /// momentum-conserving pair forces ([`super::tension`]).
    pub tension_model: TensionModel,
    /// Surface threshold l on |n| = |∇c_S| in 1/m (section 4). Default 7.065 (Kelager 2006,
    /// √(ρ0 / 20)); an interior particle has |n| ≈ 0, one on a flat surface ≈ 1/h.
    pub surface_threshold: f32,
    /// Clamp negative pressures to zero (p = k max(ρ − ρ0, 0)). Default on. Eq. 12 as written
    /// gives tension wherever the density is below ρ0, and within h of a free surface or a wall
    /// the SPH density is deficient by up to half: at a gas constant stiff enough for water
    /// (k = 200) that tension is ~100 kPa and tears the fluid apart in a few steps (measured:
    /// a resting 8000-particle tank reaches 50 m/s within 0.1 s at k = 200). Müller's k = 3
    /// keeps it mild at the cost of a 30 % compressible fluid. Clamping is the usual weakly-compressible SPH
    /// remedy (e.g. Becker & Teschner 2007; SPlisHSPlasH clamps ρ to ρ0 for the pressure).
    /// Off, eq. 12 applies as written.
    pub clamp_negative_pressure: bool,
    /// Gravity in m/s² (y up). Default (0, −9.81, 0).
    pub gravity: Vec3,
    /// Time step in seconds. Default 0.001 s (CFL 0.35 with the default k and h). With
    /// [`FluidParams::cfl`] set, the largest step the controller may take.
    pub dt: f32,
    /// Adaptive time steps: `Some(C)` takes dt = C h / v_max, further limited by the criteria
    /// the pressure method needs (sound speed, forces, viscosity; see
    /// [`super::timestep::max_dt`]), within [`FluidParams::dt_min`] .. [`FluidParams::dt`].
    /// `None` (the default): every step is `dt`.
    pub cfl: Option<f32>,
    /// The smallest adaptive step in seconds. Default 1e-5 s. A controller that wants less
    /// takes this and reports it (a run that needs it is too stiff for its resolution).
    pub dt_min: f32,
    /// The pressure solver and its knobs. Default [`PressureMethod::Muller2003`].
    pub method: PressureMethod,
    /// Which models act.
    pub models: Models,
    /// Skin of the neighbour lists, as a fraction of h (Verlet lists, see [`super::grid`]):
    /// lists of radius h (1 + skin) serve later steps until a particle has moved skin h / 2, so
    /// slow flows skip most of the cell sort and the search; the passes see the same exact
    /// lists. 0 turns it off. Default 0.2 (measured in docs/journal/2026-12-13-benchmarks.md,
    /// "Neighbour lists with a skin").
    pub neighbour_skin: f32,
    /// Memory layout of the neighbour grid.
    pub ordering: CellOrdering,
    /// Run the passes on rayon's thread pool (falls back to one thread on the web).
    pub parallel: bool,
}

impl FluidParams {
    /// Water with the documented defaults.
    pub fn water() -> Self {
        Self {
            rest_density: 998.29,
            spacing: 0.02,
            smoothing_radius: 0.04,
            gas_constant: 400.0,
            viscosity: 2.0,
            surface_tension: 0.0728,
            tension_model: TensionModel::Muller2003,
            surface_threshold: 7.065,
            clamp_negative_pressure: true,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            dt: 0.001,
            cfl: None,
            dt_min: 1e-5,
            method: PressureMethod::Muller2003,
            models: Models::default(),
            neighbour_skin: 0.2,
            ordering: CellOrdering::default(),
            parallel: true,
        }
    }

    /// Water at another spacing, with h and dt scaled to keep the neighbour count and the CFL
    /// number of the defaults.
    pub fn water_with_spacing(spacing: f32) -> Self {
        let base = Self::water();
        let scale = spacing / base.spacing;
        Self {
            spacing,
            smoothing_radius: base.smoothing_radius * scale,
            dt: base.dt * scale,
            ..base
        }
    }

    /// These parameters with the play scenes' real-time solver setting (`assets/scenes/*.ron`):
    /// DFSPH at 0.2 % density and divergence error, Courant number 0.6, steps of at most
    /// 10 ms (docs/performance.md, "Particles in real time").
    pub fn with_play_solver(self) -> Self {
        Self {
            method: PressureMethod::Dfsph(super::pressure::DfsphParams {
                density_tolerance_pct: 0.2,
                divergence_tolerance_pct: 0.2,
                ..Default::default()
            }),
            cfl: Some(0.6),
            dt: 0.01,
            ..self
        }
    }

    /// Checks every field; the first invalid one is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("rest_density", self.rest_density, "kg/m³")?;
        positive("spacing", self.spacing, "m")?;
        positive("smoothing_radius", self.smoothing_radius, "m")?;
        if self.spacing >= self.smoothing_radius {
            return Err(ParamError {
                field: "spacing",
                value: self.spacing.to_string(),
                expected: format!(
                    "a spacing smaller than smoothing_radius = {} m (h/spacing of 1.5 to 3 works well)",
                    self.smoothing_radius
                ),
            });
        }
        if self.smoothing_radius > 1000.0 * self.spacing {
            return Err(ParamError {
                field: "smoothing_radius",
                value: self.smoothing_radius.to_string(),
                expected: format!(
                    "at most 1000 × spacing ({} m): more would put billions of particles in one kernel",
                    1000.0 * self.spacing
                ),
            });
        }
        non_negative("gas_constant", self.gas_constant, "J/kg")?;
        non_negative("viscosity", self.viscosity, "Pa·s")?;
        non_negative("surface_tension", self.surface_tension, "N/m")?;
        non_negative("surface_threshold", self.surface_threshold, "1/m")?;
        if !self.gravity.is_finite() {
            return Err(ParamError {
                field: "gravity",
                value: format!("{}", self.gravity),
                expected: "a finite vector in m/s²".into(),
            });
        }
        positive("dt", self.dt, "s")?;
        if self.dt > 0.1 {
            return Err(ParamError {
                field: "dt",
                value: self.dt.to_string(),
                expected: "at most 0.1 s (an SPH step that long is never stable)".into(),
            });
        }
        if let Some(c) = self.cfl
            && !(c.is_finite() && c > 0.0 && c <= 1.0)
        {
            return Err(ParamError {
                field: "cfl",
                value: c.to_string(),
                expected: "a Courant number in (0, 1] (0.2-0.5 is usual)".into(),
            });
        }
        positive("dt_min", self.dt_min, "s")?;
        if self.cfl.is_some() && self.dt_min > self.dt {
            return Err(ParamError {
                field: "dt_min",
                value: self.dt_min.to_string(),
                expected: format!("at most dt = {} s (the largest adaptive step)", self.dt),
            });
        }
        if !(self.neighbour_skin.is_finite() && (0.0..=1.0).contains(&self.neighbour_skin)) {
            return Err(ParamError {
                field: "neighbour_skin",
                value: self.neighbour_skin.to_string(),
                expected: "a fraction of h in [0, 1] (0 turns the reuse off; 0.1-0.3 is usual)"
                    .into(),
            });
        }
        self.method.validate()?;
        Ok(())
    }
}

impl Default for FluidParams {
    fn default() -> Self {
        Self::water()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn water_defaults_are_valid() {
        FluidParams::water()
            .validate()
            .expect("defaults must validate");
        FluidParams::water_with_spacing(0.01)
            .validate()
            .expect("scaled defaults");
    }

    #[test]
    fn invalid_values_name_their_field() {
        type Edit = Box<dyn Fn(&mut FluidParams)>;
        let cases: Vec<(&str, Edit)> = vec![
            ("smoothing_radius", Box::new(|p| p.smoothing_radius = 0.0)),
            ("smoothing_radius", Box::new(|p| p.smoothing_radius = -1.0)),
            ("rest_density", Box::new(|p| p.rest_density = 0.0)),
            ("rest_density", Box::new(|p| p.rest_density = f32::NAN)),
            ("spacing", Box::new(|p| p.spacing = 0.05)),
            ("spacing", Box::new(|p| p.spacing = -0.01)),
            ("dt", Box::new(|p| p.dt = 0.0)),
            ("dt", Box::new(|p| p.dt = f32::INFINITY)),
            ("dt", Box::new(|p| p.dt = 1.0)),
            ("gas_constant", Box::new(|p| p.gas_constant = -3.0)),
            ("viscosity", Box::new(|p| p.viscosity = f32::NAN)),
            ("surface_tension", Box::new(|p| p.surface_tension = -0.1)),
            (
                "surface_threshold",
                Box::new(|p| p.surface_threshold = -1.0),
            ),
            (
                "gravity",
                Box::new(|p| p.gravity = Vec3::new(0.0, f32::NAN, 0.0)),
            ),
            ("smoothing_radius", Box::new(|p| p.smoothing_radius = 1e6)),
            ("cfl", Box::new(|p| p.cfl = Some(0.0))),
            ("cfl", Box::new(|p| p.cfl = Some(2.0))),
            ("neighbour_skin", Box::new(|p| p.neighbour_skin = -0.1)),
            ("neighbour_skin", Box::new(|p| p.neighbour_skin = f32::NAN)),
            ("dt_min", Box::new(|p| p.dt_min = -1.0)),
            (
                "dt_min",
                Box::new(|p| {
                    p.cfl = Some(0.4);
                    p.dt_min = 0.01;
                }),
            ),
            (
                "tait.speed_of_sound",
                Box::new(|p| {
                    p.method = PressureMethod::Tait(Default::default());
                    if let PressureMethod::Tait(t) = &mut p.method {
                        t.speed_of_sound = 0.0;
                    }
                }),
            ),
            (
                "dfsph.density_tolerance_pct",
                Box::new(|p| {
                    p.method = PressureMethod::Dfsph(Default::default());
                    if let PressureMethod::Dfsph(d) = &mut p.method {
                        d.density_tolerance_pct = -1.0;
                    }
                }),
            ),
        ];
        type PbfEdit = fn(&mut crate::sph::PbfParams);
        let pbf: Vec<(&str, PbfEdit)> = vec![
            ("pbf.iterations", |b| b.iterations = 0),
            ("pbf.relaxation", |b| b.relaxation = 0.0),
            ("pbf.tensile_k", |b| b.tensile_k = -0.1),
            ("pbf.tensile_dq", |b| b.tensile_dq = 1.0),
            ("pbf.xsph", |b| b.xsph = f32::NAN),
        ];
        let cases = cases
            .into_iter()
            .chain(pbf.into_iter().map(|(field, edit)| {
                let edit: Edit = Box::new(move |p: &mut FluidParams| {
                    let mut b = crate::sph::PbfParams::default();
                    edit(&mut b);
                    p.method = PressureMethod::Pbf(b);
                });
                (field, edit)
            }));
        for (field, edit) in cases {
            let mut p = FluidParams::water();
            edit(&mut p);
            let err = p
                .validate()
                .expect_err("invalid parameters must be refused");
            assert_eq!(err.field, field, "{err}");
            let text = err.to_string();
            assert!(text.contains(field) && text.contains("expected"), "{text}");
        }
    }
}
