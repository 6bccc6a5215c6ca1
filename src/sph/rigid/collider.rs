//! One collider's boundary samples for one fluid: points, normals and volumes (Akinci et al.
//! 2012, eq. 4, scaled by the γ of [`super`]'s documentation), built once per collider and fluid.

use super::SAMPLES_PER_SPACING;
use super::body::BodyMotion;
use super::map::BoundaryMap;
use super::mesh::{MeshQuery, NearestCache};
use super::shape::{Shape, ShapeError};
use crate::sph::grid::NeighbourGrid;
use crate::sph::kernel::Kernels;
use crate::sph::params::FluidParams;
use crate::sph::pressure::{DfsphGradient, DfsphParams, PressureMethod};
use glam::Vec3;
use std::sync::{Arc, OnceLock};

/// One collider's boundary samples in its local frame, with their volumes for one fluid's
/// kernel. Built once per collider and fluid; posed each step with
/// [`BoundarySet::add`](super::BoundarySet::add).
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBoundary {
    pub(super) shape: Arc<Shape>,
    /// For meshes: the closest-point structure of the safety net.
    pub(super) mesh: Option<Arc<MeshQuery>>,
    pub(super) points: Vec<Vec3>,
    pub(super) normals: Vec<Vec3>,
    /// `V_b` in m³ (see the module documentation).
    pub(super) volumes: Vec<f32>,
    spacing: f32,
    /// The fluid smoothing radius the volumes are for, m.
    smoothing_radius: f32,
    /// Bounds of the samples in the local frame.
    pub(super) local_bounds: (Vec3, Vec3),
    /// The samples' terms tabulated, made on first use ([`Self::map`]).
    map: OnceLock<Option<Arc<BoundaryMap>>>,
    /// The body's solid terms tabulated, made on first use ([`Self::solid_map`]).
    solid_map: OnceLock<Option<Arc<BoundaryMap>>>,
    /// A mesh's samples' terms corrected to the walls' continuum, tabulated, made on first
    /// use ([`Self::wall_map`]).
    wall_map: OnceLock<Option<Arc<BoundaryMap>>>,
    /// Whether a free body gives the fluid its solid ([`Self::solid_map`]): a curved
    /// primitive, for a fluid not solved by DFSPH with the poly6 pair gradient.
    solid: bool,
}

impl RigidBoundary {
    /// Samples `shape` for a fluid with `params` (sample spacing = fluid spacing /
    /// [`SAMPLES_PER_SPACING`]) and computes the sample volumes for its kernel.
    pub fn new(shape: Shape, params: &FluidParams) -> Result<Self, ShapeError> {
        let spacing = params.spacing / SAMPLES_PER_SPACING;
        let (points, normals) = shape.sample(spacing)?;
        let kernels = Kernels::new(params.smoothing_radius);
        let h = kernels.h;
        let s = params.spacing;
        // γ: a flat sampled wall matches the continuum wall at the first fluid layer (d = s/2).
        let gamma = kernels.poly6_half_space(0.5 * s)
            / (kernels.poly6_plane(0.5 * s) / kernels.poly6_plane(0.0));
        let mut grid = NeighbourGrid::new();
        grid.build_cells(&points, h, true);
        let volumes = points
            .iter()
            .map(|&p| {
                let mut sum = 0.0;
                grid.for_each_within(p, h, |_, r2| sum += kernels.poly6_inside(r2));
                gamma / sum // the sample itself is in the sum: never zero
            })
            .collect();
        let mesh = match &shape {
            Shape::TriMesh {
                vertices,
                triangles,
            } => Some(Arc::new(MeshQuery::new(vertices, triangles, h))),
            _ => None,
        };
        let local_bounds = points.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let solid = solid_for(&shape, params);
        Ok(Self {
            shape: Arc::new(shape),
            mesh,
            points,
            normals,
            volumes,
            spacing,
            smoothing_radius: params.smoothing_radius,
            local_bounds,
            map: OnceLock::new(),
            solid_map: OnceLock::new(),
            wall_map: OnceLock::new(),
            solid,
        })
    }

    /// Whether these samples were made for a fluid with `params`: the same spacing (the
    /// samples') and smoothing radius (their volumes), and the same boundary model (a curved
    /// body's solid or its samples, which the solver decides). A fluid whose spacing, h or
    /// solver changed needs new ones.
    pub fn fits(&self, params: &FluidParams) -> bool {
        self.spacing == params.spacing / SAMPLES_PER_SPACING
            && self.smoothing_radius == params.smoothing_radius
            && self.solid == solid_for(&self.shape, params)
    }

    /// The samples' terms tabulated on a grid in the collider's frame, for the fluid's kernel
    /// ([`BoundaryMap`]; what a still collider gives the fluid, and a free body that does
    /// not give its solid, at the cost of a lookup per particle instead of a gather over
    /// its samples). Built on the first call (about a million kernel sums for a glass) and
    /// shared by the colliders of the same shape; `None` if it would take more than
    /// [`super::map::MAX_NODES`] nodes.
    pub fn map(&self) -> Option<&Arc<BoundaryMap>> {
        self.map
            .get_or_init(|| {
                self.shared(MapKind::Samples, || {
                    let kernels = Kernels::new(self.smoothing_radius);
                    let (points, volumes) = (&self.points, &self.volumes);
                    // A mesh's own distance bounds the safety net's work more tightly.
                    match &self.mesh {
                        Some(mesh) => {
                            let h = kernels.h;
                            BoundaryMap::with_surface(points, volumes, &kernels, |p| {
                                mesh.distance(p).unwrap_or(h)
                            })
                        }
                        None => BoundaryMap::new(points, volumes, &kernels)
                            .map(|map| map.with_sample_spacing(self.spacing)),
                    }
                })
            })
            .as_ref()
    }

    /// The body's solid terms on a grid in its frame ([`BoundaryMap::solid`]): what a free
    /// body gives the fluid in place of its samples' sums. Built on the first call (a few to
    /// a few tens of milliseconds for the play scenes' throwables) and shared by the bodies
    /// of the same shape; `None` for boxes and meshes, for DFSPH with the poly6 pair gradient
    /// (see [`super`]) and if it would take more than [`super::map::MAX_NODES`] nodes.
    pub fn solid_map(&self) -> Option<&Arc<BoundaryMap>> {
        if !self.solid {
            return None;
        }
        self.solid_map
            .get_or_init(|| {
                self.shared(MapKind::Solid, || {
                    let kernels = Kernels::new(self.smoothing_radius);
                    let map =
                        BoundaryMap::solid(&self.points, &self.volumes, &kernels, &self.shape)?;
                    Some(map.with_sample_spacing(self.spacing))
                })
            })
            .as_ref()
    }

    /// What a still driven collider (a glass, a tank, a fixed obstacle) gives the fluid: for
    /// a triangle mesh its samples' map corrected to the walls' continuum at the nearest
    /// face ([`BoundaryMap::continuum`]), for a primitive its [`Self::map`]. The samples sit
    /// on the surface, so their sums' `∇D` has no normal part there: the water resting on a
    /// glass's wall was held by the safety net alone (1530 of `bench colliders`' 6972
    /// particles in the glass put back every step, against 560 of the tank's 8000 on its
    /// box walls). Built on the first call and shared as [`Self::map`] is.
    pub fn wall_map(&self) -> Option<&Arc<BoundaryMap>> {
        let Some(mesh) = &self.mesh else {
            return self.map();
        };
        self.wall_map
            .get_or_init(|| {
                self.shared(MapKind::Continuum, || {
                    let kernels = Kernels::new(self.smoothing_radius);
                    // The first fluid layer: half a fluid spacing out (γ's, above).
                    let first = 0.5 * self.spacing * SAMPLES_PER_SPACING;
                    BoundaryMap::continuum(&self.points, &self.volumes, &kernels, first, |p| {
                        mesh.signed_distance(p)
                    })
                })
            })
            .as_ref()
    }

    /// The map of this shape and fluid of `kind` from [`MAPS`] if one is in
    /// use, else `build`'s, entered there: the bodies of one shape for one fluid (every ball
    /// a player throws) share one. The build runs without the lock (a glass's takes seconds,
    /// and its parallel passes must not wait on threads that wait on the lock); two threads
    /// that build the same map at once each use their own.
    fn shared(
        &self,
        kind: MapKind,
        build: impl FnOnce() -> Option<BoundaryMap>,
    ) -> Option<Arc<BoundaryMap>> {
        let key = (self.spacing, self.smoothing_radius, kind);
        let find = |cache: &Maps| {
            cache
                .iter()
                .find(|(shape, k, _)| *k == key && **shape == *self.shape)
                .and_then(|(_, _, map)| map.upgrade())
        };
        let lock = || MAPS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(map) = find(&lock()) {
            return Some(map);
        }
        let map = Arc::new(build()?);
        let mut cache = lock();
        cache.retain(|(_, _, map)| map.strong_count() > 0);
        cache.push((self.shape.clone(), key, Arc::downgrade(&map)));
        Some(map)
    }

    /// The shape.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// If the world point `x` (which was at `from` a moment before) lies inside this body
    /// posed by `motion`: the nearest surface point and the outward normal there. Exact for
    /// primitives; meshes judged from `from`'s side (see [`MeshQuery::closest`]).
    pub fn penetration(&self, motion: &BodyMotion, x: Vec3, from: Vec3) -> Option<(Vec3, Vec3)> {
        penetration(&self.shape, self.mesh.as_deref(), motion, x, from, None)
    }

    /// The world-space bounds of the samples when posed by `motion`, widened by `pad`.
    pub fn bounds(&self, motion: &BodyMotion, pad: f32) -> (Vec3, Vec3) {
        let (lo, hi) = self.local_bounds;
        let (c, e) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        // The rotated box's extent along each world axis: |R| e.
        let m = glam::Mat3::from_quat(motion.rotation);
        let extent = Vec3::new(
            m.row(0).abs().dot(e),
            m.row(1).abs().dot(e),
            m.row(2).abs().dot(e),
        ) + Vec3::splat(pad);
        let centre = motion.translation + motion.rotation * c;
        (centre - extent, centre + extent)
    }

    /// Sample positions in the local frame.
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// Outward unit normals of the samples in the local frame.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// Sample volumes `V_b` in m³.
    pub fn volumes(&self) -> &[f32] {
        &self.volumes
    }

    /// The sample spacing in metres.
    pub fn spacing(&self) -> f32 {
        self.spacing
    }
}

/// If the world point `x` (at `from` a moment before) is inside `shape` posed by `motion`: the
/// nearest surface point and the outward normal, in world coordinates. Primitives exactly;
/// meshes through their `mesh` query, judged from `from`'s side (none without one), through
/// `cache` if given ([`MeshQuery::closest_cached`]: the same answer).
#[inline]
pub(super) fn penetration(
    shape: &Shape,
    mesh: Option<&MeshQuery>,
    motion: &BodyMotion,
    x: Vec3,
    from: Vec3,
    cache: Option<&mut NearestCache>,
) -> Option<(Vec3, Vec3)> {
    let inv = motion.rotation.inverse();
    let local = inv * (x - motion.translation);
    let hit = match (shape, mesh) {
        (Shape::TriMesh { .. }, Some(mesh)) => {
            let from = inv * (from - motion.translation);
            // A moving mesh forgives `from` a little behind a face (see `closest_within`).
            let slack = if motion.is_still() { 1e-4 } else { 0.01 };
            match cache {
                Some(cache) => mesh.closest_cached(local, from, slack, cache),
                None => mesh.closest_within(local, from, slack),
            }
            .filter(|(q, n)| (local - *q).dot(*n) < 0.0)
        }
        (Shape::TriMesh { .. }, None) => None,
        (shape, _) => shape.penetration(local),
    };
    hit.map(|(q, n)| {
        (
            motion.translation + motion.rotation * q,
            motion.rotation * n,
        )
    })
}

/// The maps in use, by shape and (sample spacing, h, kind): a map lives as long as a
/// collider holds it.
type Maps = Vec<(
    Arc<Shape>,
    (f32, f32, MapKind),
    std::sync::Weak<BoundaryMap>,
)>;

/// Which of a collider's maps: its samples' sums ([`RigidBoundary::map`]), its solid
/// ([`RigidBoundary::solid_map`]) or a mesh's samples' corrected to the walls' continuum
/// ([`RigidBoundary::wall_map`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MapKind {
    Samples,
    Solid,
    Continuum,
}
static MAPS: std::sync::Mutex<Maps> = std::sync::Mutex::new(Vec::new());

/// Whether a free body of `shape` gives a fluid with `params` its solid (see [`super`]): a
/// curved primitive, for a fluid not solved by DFSPH with the poly6 pair gradient.
fn solid_for(shape: &Shape, params: &FluidParams) -> bool {
    matches!(
        shape,
        Shape::Ball { .. } | Shape::Capsule { .. } | Shape::Cylinder { .. }
    ) && !matches!(
        params.method,
        PressureMethod::Dfsph(DfsphParams {
            gradient: DfsphGradient::Poly6,
            ..
        })
    )
}
