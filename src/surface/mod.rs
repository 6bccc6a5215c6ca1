//! The fluid's surface as a triangle mesh: marching cubes (Lorensen & Cline 1987) on the
//! colour field c_S (Müller et al. 2003, eq. 15) over a sparse band around the particles,
//! walked from the surface particles (section 5). No Bevy import.
//!
//! ```
//! use tidepool::sph::{scenario, FluidParams, Solver};
//! use tidepool::surface::{SurfaceMesh, SurfaceMesher};
//! let mut s = scenario::resting_tank(FluidParams::water(), 1000, 1.0)?;
//! Solver::new().step(&mut s.fluid, &s.container, &[])?;
//! let (mut mesher, mut mesh) = (SurfaceMesher::for_fluid(&s.fluid), SurfaceMesh::default());
//! mesher.mesh(&s.fluid, &mut mesh);
//! assert!(mesh.open_edges().is_empty(), "closed");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod field;
pub mod march;
pub mod mesh;
pub mod smooth;
pub mod table;

pub use field::ColourField;
pub use march::{Mesher, ScalarField};
pub use mesh::{SurfaceMesh, write_ply};
pub use smooth::Smoother;

use crate::sph::Fluid;
use glam::Vec3;

/// The iso-value of c_S at the surface: half of its value in the bulk (≈ 1).
pub const DEFAULT_ISO: f32 = 0.5;

/// Surface extraction for one fluid with a reusable workspace: nothing is allocated per frame
/// once the buffers have grown.
#[derive(Clone, Debug)]
pub struct SurfaceMesher {
    /// Marching cubes (grid spacing default h/2, iso-value [`DEFAULT_ISO`]).
    pub mesher: Mesher,
    field: ColourField,
    seeds: Vec<(Vec3, Vec3)>,
    /// Taubin λ|μ smoothing pairs after each extraction (0, the default: none; see
    /// [`smooth`]).
    pub smoothing: u32,
    smoother: Smoother,
    /// Wall time of the last [`SurfaceMesher::mesh`]: building the field's particle grid,
    /// and the walk (field values, cells, triangles, smoothing).
    pub last_timings: (std::time::Duration, std::time::Duration),
}

impl SurfaceMesher {
    /// A mesher for `fluid`'s kernel: grid spacing h/2.
    pub fn for_fluid(fluid: &Fluid) -> Self {
        Self::new(0.5 * fluid.kernels().h, DEFAULT_ISO)
    }

    /// A mesher with grid spacing `cell` (metres) and iso-value `iso`.
    pub fn new(cell: f32, iso: f32) -> Self {
        Self {
            mesher: Mesher::new(cell, iso),
            field: ColourField::new(),
            seeds: Vec::new(),
            smoothing: 0,
            smoother: Smoother::new(),
            last_timings: Default::default(),
        }
    }

    /// The surface of `fluid` into `out`. The walk starts from the surface particles
    /// (|n| > l, section 4) towards −n, or from every particle if the fluid does not track
    /// its surface; up to 2h along the way.
    pub fn mesh(&mut self, fluid: &Fluid, out: &mut SurfaceMesh) {
        let t0 = web_time::Instant::now();
        self.field.update(fluid);
        let t1 = web_time::Instant::now();
        let p = &fluid.particles;
        self.seeds.clear();
        let tracked = p.surface.iter().any(|s| *s);
        for i in 0..p.len() {
            if !tracked || p.surface[i] {
                let outward = if p.normal[i] == Vec3::ZERO {
                    Vec3::Y
                } else {
                    -p.normal[i]
                };
                self.seeds.push((p.position[i], outward));
            }
        }
        let reach = (2.0 * fluid.kernels().h / self.mesher.cell).ceil() as u32 + 1;
        self.mesher
            .walk(&self.field, self.seeds.iter().copied(), reach, out);
        self.smoother.smooth(out, self.smoothing);
        self.last_timings = (t1 - t0, t1.elapsed());
    }

    /// The colour field of the last [`SurfaceMesher::mesh`].
    pub fn field(&self) -> &ColourField {
        &self.field
    }
}
