//! The scene file schema: what a RON file under `assets/scenes/` may say. Every field has a
//! default, so a scene says only what it needs; unknown fields are errors. docs/scenes.md
//! documents each field with an example.

use serde::Deserialize;

/// A vector in metres (or m/s, m/s², a direction), written `(x, y, z)`; y is up.
pub type V3 = [f32; 3];

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// Shown in the window title and the run summary. Default: empty.
    pub name: String,
    /// Free text. Default: empty.
    pub description: String,
    /// The box that holds the fluid and the bodies.
    pub container: ContainerSpec,
    /// Gravity in m/s². Default (0, −9.81, 0).
    pub gravity: V3,
    /// SPH parameters shared by all fluids (a fluid may override some).
    pub solver: SolverSpec,
    /// Bodies of fluid. Default: none.
    pub fluids: Vec<FluidSpec>,
    /// Rigid bodies. Default: none.
    pub bodies: Vec<BodySpec>,
    /// Sources that pour particles into a fluid. Default: none.
    pub emitters: Vec<EmitterSpec>,
    /// Sinks that remove a fluid's particles (the only way particles leave). Default: none.
    pub drains: Vec<DrainSpec>,
    /// External force fields acting on the fluid. Default: none.
    pub fields: Vec<FieldSpec>,
    /// Where the sandbox camera starts. Default: none (framed on the container).
    pub camera: Option<CameraSpec>,
    /// The volume of water in m³ that a particle budget (`--particles`) spreads its
    /// particles over. Default: the fluids' blocks; a scene that fills by emitters gives the
    /// water it holds (without blocks or this: a quarter of the container).
    pub water_volume: Option<f32>,
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            name: String::new(),
            description: String::new(),
            container: ContainerSpec::default(),
            gravity: [0.0, -9.81, 0.0],
            solver: SolverSpec::default(),
            fluids: Vec::new(),
            bodies: Vec::new(),
            emitters: Vec::new(),
            drains: Vec::new(),
            fields: Vec::new(),
            camera: None,
            water_volume: None,
        }
    }
}

/// An axis-aligned box container with closed walls.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContainerSpec {
    /// Lower corner in metres. Default (0, 0, 0).
    pub min: V3,
    /// Upper corner in metres. Default (1, 1, 1).
    pub max: V3,
    /// Fraction of the normal velocity kept when a particle hits a wall, 0..=1. Default 0.
    pub restitution: f32,
}

impl Default for ContainerSpec {
    fn default() -> Self {
        Self {
            min: [0.0; 3],
            max: [1.0; 3],
            restitution: 0.0,
        }
    }
}

/// Cell ordering of the neighbour grid (see `sph::CellOrdering`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
pub enum OrderingSpec {
    /// Z-order (Morton) curve. The default.
    #[default]
    ZOrder,
    /// Row-major cells.
    RowMajor,
    /// Arrays left unsorted (baseline for measurements).
    Unsorted,
}

/// Which models act (see `sph::Models`). All on by default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelsSpec {
    /// Pressure (eqs. 10, 12).
    pub pressure: bool,
    /// Viscosity (eq. 14).
    pub viscosity: bool,
    /// Colour-field surface tension (eqs. 15-19).
    pub surface_tension: bool,
    /// Surface particle flags (|n| > l) even without surface tension.
    pub track_surface: bool,
    /// Gravity.
    pub gravity: bool,
}

impl Default for ModelsSpec {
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

/// The pressure solver (see `sph::pressure`). Its knobs are the section of the same name
/// (`tait`, `dfsph`, `pbf`); the sections of other methods are ignored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
pub enum MethodSpec {
    /// Müller et al. 2003: ideal-gas pressure k (ρ − ρ0), explicit. The default.
    #[default]
    Muller2003,
    /// Becker & Teschner 2007: Tait's equation of state, explicit (knobs: `tait`).
    Tait,
    /// Bender & Koschier 2015/2017: divergence-free SPH, implicit (knobs: `dfsph`).
    Dfsph,
    /// Macklin & Müller 2013: position-based fluids, fixed iterations (knobs: `pbf`).
    Pbf,
}

/// The surface-tension force (see `sph::tension`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
pub enum TensionModelSpec {
    /// Müller et al. 2003, eq. 19: the colour field's curvature on each surface particle.
    #[default]
    Muller2003,
    /// Akinci, Akinci & Teschner 2013: cohesion and curvature between pairs; keeps momentum.
    Akinci2013,
}

/// Knobs of `method: Tait`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaitSpec {
    /// Speed of sound c in m/s (B = ρ0 c² / 7). Default 30.
    pub speed_of_sound: f32,
}

impl Default for TaitSpec {
    fn default() -> Self {
        Self {
            speed_of_sound: crate::sph::TaitParams::default().speed_of_sound,
        }
    }
}

/// Knobs of `method: Dfsph`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DfsphSpec {
    /// Mean predicted compression at which the density solve stops, per cent. Default 0.1.
    pub density_tolerance_pct: f32,
    /// Mean compression rate × dt at which the divergence solve stops, per cent. Default 0.1.
    pub divergence_tolerance_pct: f32,
    /// Run the divergence-free solve. Default true.
    pub divergence: bool,
    /// Most iterations per solve. Default 100.
    pub max_iterations: u32,
    /// Fraction of the last step's pressure that starts the density solve, 0..=1. Default 0.5.
    pub warm_start: f32,
    /// The fluid pairs' kernel gradient in the solves. Default `Spiky`.
    pub gradient: DfsphGradientSpec,
}

/// The kernel gradient of DFSPH's fluid pairs (see `sph::DfsphGradient`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
pub enum DfsphGradientSpec {
    /// Müller et al. 2003's spiky gradient (eq. 21) throughout.
    #[default]
    Spiky,
    /// Poly6's (the density's kernel) beyond its peak, rising like spiky's inside it.
    Poly6,
}

impl Default for DfsphSpec {
    fn default() -> Self {
        let d = crate::sph::DfsphParams::default();
        Self {
            density_tolerance_pct: d.density_tolerance_pct,
            divergence_tolerance_pct: d.divergence_tolerance_pct,
            divergence: d.divergence,
            max_iterations: d.max_iterations,
            warm_start: d.warm_start,
            gradient: match d.gradient {
                crate::sph::DfsphGradient::Poly6 => DfsphGradientSpec::Poly6,
                crate::sph::DfsphGradient::Spiky => DfsphGradientSpec::Spiky,
            },
        }
    }
}

/// Knobs of `method: Pbf`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PbfSpec {
    /// Jacobi iterations per step. Default 4.
    pub iterations: u32,
    /// Constraint-force mixing ε, relative to the rest state's constraint gradient. Default 0.1.
    pub relaxation: f32,
    /// Artificial-pressure strength k (tensile-instability term), 0..=1. Default 0.1.
    pub tensile_k: f32,
    /// Δq of the artificial pressure, a fraction of h in (0, 1). Default 0.2.
    pub tensile_dq: f32,
    /// XSPH viscosity c: the fraction of the relative velocity removed per step. Default 0.05.
    pub xsph: f32,
}

impl Default for PbfSpec {
    fn default() -> Self {
        let d = crate::sph::PbfParams::default();
        Self {
            iterations: d.iterations,
            relaxation: d.relaxation,
            tensile_k: d.tensile_k,
            tensile_dq: d.tensile_dq,
            xsph: d.xsph,
        }
    }
}

/// SPH parameters (Müller et al. 2003); the defaults are `FluidParams::water()`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    /// The pressure solver. Default `Muller2003`.
    pub method: MethodSpec,
    /// Knobs of `method: Tait`.
    pub tait: TaitSpec,
    /// Knobs of `method: Dfsph`.
    pub dfsph: DfsphSpec,
    /// Knobs of `method: Pbf`.
    pub pbf: PbfSpec,
    /// Time step in seconds (with `cfl`, the largest). Default per method: Muller2003
    /// 0.05 s/m × spacing (0.001 s at 2 cm, CFL 0.35); Tait 0.4 h / c; Dfsph 0.2 s/m ×
    /// spacing (0.004 s at 2 cm).
    pub dt: Option<f32>,
    /// Courant number C: adaptive steps dt = C h / v_max within dt_min .. dt (plus the
    /// method's other criteria). Default: none (fixed dt).
    pub cfl: Option<f32>,
    /// The smallest adaptive step in seconds. Default 1e-5.
    pub dt_min: f32,
    /// Particle spacing in metres. Default 0.02.
    pub spacing: f32,
    /// Smoothing radius h in metres. Default: 2 × spacing.
    pub smoothing_radius: Option<f32>,
    /// Rest density ρ0 in kg/m³. Default 998.29.
    pub rest_density: f32,
    /// Gas constant k in m²/s². Default 400.
    pub gas_constant: f32,
    /// Viscosity μ in Pa·s. Default 2.
    pub viscosity: f32,
    /// Surface tension σ in N/m. Default 0.0728.
    pub surface_tension: f32,
    /// The force σ drives: `Muller2003` (eq. 19, the default) or `Akinci2013` (pair forces).
    pub surface_tension_model: TensionModelSpec,
    /// Surface threshold l in 1/m. Default 7.065.
    pub surface_threshold: f32,
    /// Clamp negative pressure to zero. Default true.
    pub clamp_negative_pressure: bool,
    /// Which models act.
    pub models: ModelsSpec,
    /// Skin of the neighbour lists as a fraction of h (0: rebuilt every step). Default 0.2.
    pub neighbour_skin: f32,
    /// Grid cell ordering. Default ZOrder.
    pub ordering: OrderingSpec,
    /// Run the passes on all cores. Default true.
    pub parallel: bool,
}

impl Default for SolverSpec {
    fn default() -> Self {
        let w = crate::sph::FluidParams::water();
        Self {
            method: MethodSpec::default(),
            tait: TaitSpec::default(),
            dfsph: DfsphSpec::default(),
            pbf: PbfSpec::default(),
            dt: None,
            cfl: None,
            dt_min: w.dt_min,
            spacing: w.spacing,
            smoothing_radius: None,
            rest_density: w.rest_density,
            gas_constant: w.gas_constant,
            viscosity: w.viscosity,
            surface_tension: w.surface_tension,
            surface_tension_model: TensionModelSpec::default(),
            surface_threshold: w.surface_threshold,
            clamp_negative_pressure: w.clamp_negative_pressure,
            models: ModelsSpec::default(),
            neighbour_skin: w.neighbour_skin,
            ordering: OrderingSpec::default(),
            parallel: w.parallel,
        }
    }
}

/// One body of fluid: blocks of particles on a lattice, and the parameters it overrides.
#[derive(Clone, Debug, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidSpec {
    /// Name. Default `fluid<i>`.
    pub name: String,
    /// Boxes filled with particles. Default: none (an emitter may fill the fluid).
    pub blocks: Vec<BlockSpec>,
    /// Particle spacing in metres. Default: `solver.spacing`.
    pub spacing: Option<f32>,
    /// Instead of a spacing: about this many particles over all blocks (the spacing is then
    /// (total block volume / particles)^(1/3)).
    pub particles: Option<u64>,
    /// Rest density override in kg/m³. Default: `solver.rest_density`.
    pub rest_density: Option<f32>,
    /// Viscosity override in Pa·s. Default: `solver.viscosity`.
    pub viscosity: Option<f32>,
    /// Gas constant override in m²/s². Default: `solver.gas_constant`.
    pub gas_constant: Option<f32>,
    /// Surface tension override in N/m. Default: `solver.surface_tension`.
    pub surface_tension: Option<f32>,
}

/// A box of fluid.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BlockSpec {
    /// Lower corner in metres. Default (0, 0, 0).
    pub min: V3,
    /// Upper corner in metres. Default (0.1, 0.1, 0.1).
    pub max: V3,
    /// Initial velocity in m/s. Default (0, 0, 0).
    pub velocity: V3,
}

impl Default for BlockSpec {
    fn default() -> Self {
        Self {
            min: [0.0; 3],
            max: [0.1; 3],
            velocity: [0.0; 3],
        }
    }
}

/// The shape of a rigid body, in its own frame (centred on its position).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub enum ShapeSpec {
    /// A box with these half extents in metres.
    Cuboid {
        /// Half extents (x, y, z) in metres.
        half_extents: V3,
    },
    /// A sphere.
    Ball {
        /// Radius in metres.
        radius: f32,
    },
    /// A capsule along y.
    Capsule {
        /// Half the length of the cylindrical part, in metres.
        half_height: f32,
        /// Radius in metres.
        radius: f32,
    },
    /// A cylinder along y.
    Cylinder {
        /// Half the height in metres.
        half_height: f32,
        /// Radius in metres.
        radius: f32,
    },
    /// A drinking glass along y, open at the top (a triangle-mesh collider of its walls and
    /// base), centred at its position.
    Glass {
        /// Outer radius in metres.
        radius: f32,
        /// Height in metres.
        height: f32,
        /// Thickness of the wall and the base in metres.
        wall: f32,
    },
    /// A sealed box-shaped tank (a triangle-mesh collider of its walls, lid included), centred
    /// at its position.
    HollowBox {
        /// Half extents of the cavity in metres.
        inner_half_extents: V3,
        /// Thickness of every wall in metres.
        wall: f32,
    },
    /// An open box, a boat's hull (a triangle-mesh boundary for the fluid; five cuboids for
    /// rapier, so that it can float), centred at its position, open at the top.
    Hull {
        /// Half extents of the cavity in metres (its top is the rim).
        inner_half_extents: V3,
        /// Thickness of the walls and the bottom in metres.
        wall: f32,
    },
}

/// Segments around a [`ShapeSpec::Glass`].
pub const GLASS_SEGMENTS: u32 = 48;

impl Default for ShapeSpec {
    fn default() -> Self {
        ShapeSpec::Cuboid {
            half_extents: [0.05; 3],
        }
    }
}

impl ShapeSpec {
    /// The core's shape (meshes built here; `None` if the sizes are invalid).
    pub fn to_shape(&self) -> Option<crate::sph::Shape> {
        use crate::sph::Shape;
        let v = |a: V3| glam::Vec3::from_array(a);
        Some(match *self {
            ShapeSpec::Cuboid { half_extents } => Shape::Cuboid {
                half_extents: v(half_extents),
            },
            ShapeSpec::Ball { radius } => Shape::Ball { radius },
            ShapeSpec::Capsule {
                half_height,
                radius,
            } => Shape::Capsule {
                half_height,
                radius,
            },
            ShapeSpec::Cylinder {
                half_height,
                radius,
            } => Shape::Cylinder {
                half_height,
                radius,
            },
            ShapeSpec::Glass {
                radius,
                height,
                wall,
            } => Shape::glass(radius, height, wall, GLASS_SEGMENTS).ok()?,
            ShapeSpec::HollowBox {
                inner_half_extents,
                wall,
            } => Shape::hollow_box(v(inner_half_extents), wall).ok()?,
            ShapeSpec::Hull {
                inner_half_extents,
                wall,
            } => Shape::hull(v(inner_half_extents), wall).ok()?,
        })
    }

    /// Volume in m³.
    pub fn volume(&self) -> f32 {
        use std::f32::consts::PI;
        match *self {
            ShapeSpec::Cuboid { half_extents: e } => 8.0 * e[0] * e[1] * e[2],
            ShapeSpec::Ball { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            ShapeSpec::Capsule {
                half_height,
                radius,
            } => PI * radius * radius * (2.0 * half_height + 4.0 / 3.0 * radius),
            ShapeSpec::Cylinder {
                half_height,
                radius,
            } => PI * radius * radius * 2.0 * half_height,
            ShapeSpec::Glass {
                radius,
                height,
                wall,
            } => PI * (radius * radius * height - (radius - wall).powi(2) * (height - wall)),
            ShapeSpec::HollowBox {
                inner_half_extents: e,
                wall,
            } => 8.0 * ((e[0] + wall) * (e[1] + wall) * (e[2] + wall) - e[0] * e[1] * e[2]),
            ShapeSpec::Hull {
                inner_half_extents: e,
                wall,
            } => {
                4.0 * (e[0] + wall) * (2.0 * e[1] + wall) * (e[2] + wall) - 8.0 * e[0] * e[1] * e[2]
            }
        }
    }
}

/// A rigid body.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodySpec {
    /// Name, used in `bodies_*.csv`; unique. Default `body<i>`.
    pub name: String,
    /// Shape. Default a 10 cm cube.
    pub shape: ShapeSpec,
    /// Density in kg/m³ (give this or `mass`). Default 500 if neither is given.
    pub density: Option<f32>,
    /// Mass in kg (give this or `density`).
    pub mass: Option<f32>,
    /// Centre in metres. Default (0.5, 0.5, 0.5).
    pub position: V3,
    /// Orientation as rotations about x, then y, then z, in degrees. Default (0, 0, 0).
    pub rotation_degrees: V3,
    /// Linear velocity in m/s. Default (0, 0, 0).
    pub linear_velocity: V3,
    /// Angular velocity in rad/s. Default (0, 0, 0).
    pub angular_velocity: V3,
    /// Fixed (static) instead of dynamic. Default false.
    pub fixed: bool,
    /// Coulomb friction coefficient. Default 0.5.
    pub friction: f32,
    /// Restitution of contacts between bodies, 0..=1. Default 0.1.
    pub restitution: f32,
    /// A particle sensor instead of a solid body: the water flows through it and it counts
    /// (or drains) the particles inside its shape each tick. A sensor is fixed and has no
    /// mass. Default `Off`.
    pub sensor: SensorSpec,
}

/// What a body's [`BodySpec::sensor`] does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum SensorSpec {
    /// A solid body (the default).
    #[default]
    Off,
    /// Counts the particles inside (the plugin's `FluidSensor`; shown in the panel, in the
    /// JSON summary's `sensors`).
    Count,
    /// Removes the particles inside, counted as drained (a drain of the body's shape).
    Drain,
}

impl Default for BodySpec {
    fn default() -> Self {
        Self {
            name: String::new(),
            shape: ShapeSpec::default(),
            density: None,
            mass: None,
            position: [0.5; 3],
            rotation_degrees: [0.0; 3],
            linear_velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            fixed: false,
            friction: 0.5,
            restitution: 0.1,
            sensor: SensorSpec::Off,
        }
    }
}

/// A sphere that removes the particles of one fluid entering it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrainSpec {
    /// Index into `fluids` of the fluid it drains. Default 0.
    pub fluid: usize,
    /// Centre in metres. Default (0.5, 0, 0.5).
    pub position: V3,
    /// Radius in metres. Default 0.05.
    pub radius: f32,
    /// Opening time in seconds. Default 0.
    pub start: f32,
    /// Closing time in seconds. Default: never.
    pub stop: Option<f32>,
}

impl Default for DrainSpec {
    fn default() -> Self {
        Self {
            fluid: 0,
            position: [0.5, 0.0, 0.5],
            radius: 0.05,
            start: 0.0,
            stop: None,
        }
    }
}

/// A circular nozzle that pours particles of one fluid.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EmitterSpec {
    /// Index into `fluids` of the fluid that receives the particles. Default 0.
    pub fluid: usize,
    /// Centre of the nozzle in metres. Default (0.5, 0.8, 0.5).
    pub position: V3,
    /// Direction of the jet (normalised on load). Default (0, −1, 0).
    pub direction: V3,
    /// Jet speed in m/s. Default 1.
    pub speed: f32,
    /// Particles per second. Default: the rate at which the emitted layers keep the fluid's
    /// spacing (π r² speed / spacing³); at most twice that is accepted.
    pub rate: Option<f32>,
    /// Nozzle radius in metres. Default 0.04.
    pub radius: f32,
    /// Start time in seconds. Default 0.
    pub start: f32,
    /// Stop time in seconds. Default: never.
    pub stop: Option<f32>,
    /// The most particles this emitter adds in all. Default 100 000.
    pub max_particles: u64,
}

impl Default for EmitterSpec {
    fn default() -> Self {
        Self {
            fluid: 0,
            position: [0.5, 0.8, 0.5],
            direction: [0.0, -1.0, 0.0],
            speed: 1.0,
            rate: None,
            radius: 0.04,
            start: 0.0,
            stop: None,
            max_particles: 100_000,
        }
    }
}

/// The kind of a force field (see `sph::FieldKind`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub enum FieldKindSpec {
    /// Pushes away from the centre (pulls in with a negative strength).
    Radial,
    /// Spins about an axis through the centre.
    Swirl {
        /// Axis direction.
        axis: V3,
    },
    /// Pushes along one direction.
    Directional {
        /// Direction.
        direction: V3,
    },
}

/// A force field: an acceleration inside a sphere, falling off linearly to its rim.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldSpec {
    /// Kind. Default Radial.
    pub kind: FieldKindSpec,
    /// Centre in metres. Default (0.5, 0.5, 0.5).
    pub position: V3,
    /// Radius in metres. Default 0.2.
    pub radius: f32,
    /// Acceleration at the centre in m/s². Default 10.
    pub strength: f32,
    /// Start time in seconds. Default 0.
    pub start: f32,
    /// Stop time in seconds. Default: never.
    pub stop: Option<f32>,
}

impl Default for FieldSpec {
    fn default() -> Self {
        Self {
            kind: FieldKindSpec::Radial,
            position: [0.5; 3],
            radius: 0.2,
            strength: 10.0,
            start: 0.0,
            stop: None,
        }
    }
}

/// The camera's starting pose.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Eye position in metres. Default (0.5, 1.2, 2.2).
    pub position: V3,
    /// Point looked at. Default (0.5, 0.3, 0.5).
    pub look_at: V3,
    /// Vertical field of view in degrees. Default 45.
    pub fov_degrees: f32,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            position: [0.5, 1.2, 2.2],
            look_at: [0.5, 0.3, 0.5],
            fov_degrees: 45.0,
        }
    }
}
