//! Marching cubes on analytic fields (closed manifold, area and volume against the formulas),
//! the walk against the dense pass, and the surface of a resting tank.

use glam::Vec3;
use std::collections::HashSet;
use std::f64::consts::PI;
use tidepool::sph::{FluidParams, Solver, scenario};
use tidepool::surface::{Mesher, ScalarField, SurfaceMesh, SurfaceMesher};

/// A union of balls: f = max_i (r_i − |x − c_i|), inside where f ≥ 0.
struct Balls(Vec<(Vec3, f32)>);

impl ScalarField for Balls {
    fn value(&self, p: Vec3) -> f32 {
        self.0
            .iter()
            .map(|(c, r)| r - (p - *c).length())
            .fold(f32::NEG_INFINITY, f32::max)
    }
    fn gradient(&self, p: Vec3) -> Vec3 {
        let (c, _) = self
            .0
            .iter()
            .max_by(|a, b| (a.1 - (p - a.0).length()).total_cmp(&(b.1 - (p - b.0).length())))
            .unwrap();
        -(p - *c).normalize_or(Vec3::Y)
    }
}

/// A torus about the y axis: radius `big` to the tube's centre, tube radius `small`.
struct Torus {
    big: f32,
    small: f32,
}

impl ScalarField for Torus {
    fn value(&self, p: Vec3) -> f32 {
        let q = ((p.x * p.x + p.z * p.z).sqrt() - self.big, p.y);
        self.small - (q.0 * q.0 + q.1 * q.1).sqrt()
    }
    fn gradient(&self, p: Vec3) -> Vec3 {
        let rho = (p.x * p.x + p.z * p.z).sqrt().max(1e-9);
        let ring = Vec3::new(p.x / rho * self.big, 0.0, p.z / rho * self.big);
        -(p - ring).normalize_or(Vec3::Y)
    }
}

/// The triangles as position triples (each rotated to start at its smallest vertex), for
/// comparing meshes whose vertex numbering differs.
fn triangle_set(m: &SurfaceMesh) -> HashSet<[[u32; 3]; 3]> {
    m.triangles
        .iter()
        .map(|t| {
            let v = t.map(|i| m.positions[i as usize].to_array().map(f32::to_bits));
            let k = (0..3).min_by_key(|&k| v[k]).unwrap();
            [v[k], v[(k + 1) % 3], v[(k + 2) % 3]]
        })
        .collect()
}

fn check(name: &str, m: &SurfaceMesh, area: f64, volume: f64, tol: f64) {
    assert!(!m.triangles.is_empty(), "{name}: no triangles");
    let open = m.open_edges();
    assert!(
        open.is_empty(),
        "{name}: {} open or inconsistent edges",
        open.len()
    );
    assert_eq!(m.degenerate_triangles(), 0, "{name}: degenerate triangles");
    let (a, v) = (m.area(), m.volume());
    assert!(
        (a / area - 1.0).abs() < tol,
        "{name}: area {a:.6} m², analytic {area:.6} m²"
    );
    assert!(
        (v / volume - 1.0).abs() < tol,
        "{name}: volume {v:.6} m³, analytic {volume:.6} m³"
    );
}

#[test]
fn a_sphere_a_torus_and_two_merging_spheres_are_closed_with_the_right_area_and_volume() {
    let r = 0.1_f32;
    let cell = 0.004;
    let mut mesher = Mesher::new(cell, 0.0);
    let mut mesh = SurfaceMesh::default();

    let sphere = Balls(vec![(Vec3::new(0.013, -0.007, 0.021), r)]);
    mesher.walk(
        &sphere,
        [(Vec3::new(0.013, 0.09, 0.021), Vec3::Y)],
        10,
        &mut mesh,
    );
    let r64 = r as f64;
    check(
        "sphere",
        &mesh,
        4.0 * PI * r64 * r64,
        4.0 / 3.0 * PI * r64.powi(3),
        0.02,
    );

    let torus = Torus {
        big: 0.2,
        small: 0.06,
    };
    mesher.walk(
        &torus,
        [(Vec3::new(0.25, 0.0, 0.0), Vec3::X)],
        10,
        &mut mesh,
    );
    let (big, small) = (0.2_f64, 0.06_f64);
    check(
        "torus",
        &mesh,
        4.0 * PI * PI * big * small,
        2.0 * PI * PI * big * small * small,
        0.02,
    );

    // Two balls of radius r whose centres are r apart: the union.
    let d = r64;
    let two = Balls(vec![(Vec3::ZERO, r), (Vec3::new(r, 0.0, 0.0), r)]);
    mesher.walk(
        &two,
        [(Vec3::new(-0.09, 0.0, 0.0), -Vec3::X)],
        10,
        &mut mesh,
    );
    // A cap of height h = r − d/2 on each ball lies inside the other.
    let h = r64 - d / 2.0;
    let cap_volume = PI * h * h * (3.0 * r64 - h) / 3.0;
    let cap_area = 2.0 * PI * r64 * h;
    check(
        "two merging spheres",
        &mesh,
        2.0 * (4.0 * PI * r64 * r64 - cap_area),
        2.0 * (4.0 / 3.0 * PI * r64.powi(3) - cap_volume),
        0.02,
    );
}

#[test]
fn the_surface_walk_gives_the_same_triangles_as_every_cell() {
    let torus = Torus {
        big: 0.2,
        small: 0.06,
    };
    let mut mesher = Mesher::new(0.01, 0.0);
    let (mut walked, mut dense) = (SurfaceMesh::default(), SurfaceMesh::default());
    mesher.walk(
        &torus,
        [(Vec3::new(0.25, 0.0, 0.0), Vec3::X)],
        10,
        &mut walked,
    );
    let walked_points = mesher.evaluated_points();
    mesher.dense(&torus, Vec3::splat(-0.3), Vec3::splat(0.3), &mut dense);
    assert_eq!(
        triangle_set(&walked),
        triangle_set(&dense),
        "walk and dense pass differ"
    );
    assert!(
        walked_points * 4 < mesher.evaluated_points(),
        "the walk evaluated {walked_points} grid points, the dense pass {}",
        mesher.evaluated_points()
    );

    // The same on a fluid: a dam break after 0.2 s, walked from its surface particles.
    let mut s = scenario::dam_break(FluidParams::water(), 4000).unwrap();
    let mut solver = Solver::new();
    for _ in 0..200 {
        solver.step(&mut s.fluid, &s.container, &[]).unwrap();
    }
    let mut surface = SurfaceMesher::for_fluid(&s.fluid);
    surface.mesh(&s.fluid, &mut walked);
    let field = surface.field().clone();
    let h = s.fluid.kernels().h;
    let mut oracle = Mesher::new(surface.mesher.cell, surface.mesher.iso);
    oracle.dense(
        &field,
        s.container.min - Vec3::splat(2.0 * h),
        s.container.max + Vec3::splat(2.0 * h),
        &mut dense,
    );
    assert_eq!(
        triangle_set(&walked),
        triangle_set(&dense),
        "the walk from the surface particles missed or added triangles"
    );
    assert!(
        walked.open_edges().is_empty(),
        "the dam break's surface is open"
    );
}

/// A tank of 8000 particles of water after `steps` steps of 1 ms.
fn settling_tank(steps: usize) -> scenario::Scenario {
    let mut s = scenario::resting_tank(FluidParams::water(), 8000, 1.0).unwrap();
    let mut solver = Solver::new();
    for _ in 0..steps {
        solver.step(&mut s.fluid, &s.container, &[]).unwrap();
    }
    s
}

#[test]
fn a_resting_tank_encloses_the_volume_of_its_water() {
    let s = settling_tank(1500);
    let mut surface = SurfaceMesher::for_fluid(&s.fluid);
    let mut mesh = SurfaceMesh::default();
    surface.mesh(&s.fluid, &mut mesh);
    assert!(mesh.open_edges().is_empty(), "the tank's surface is open");
    let water = s.fluid.len() as f64 * s.fluid.particle_mass() as f64
        / s.fluid.params().rest_density as f64;
    let v = mesh.volume();
    assert!(
        (v / water - 1.0).abs() < 0.05,
        "the surface encloses {v:.5} m³, the water's volume is {water:.5} m³"
    );
}

/// Mean angle in radians between the normals of triangles that share an edge, over the
/// triangles `keep` selects: the mesh's roughness at the grid's scale.
fn roughness(m: &SurfaceMesh, keep: impl Fn(Vec3) -> bool) -> f64 {
    let normal = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    };
    let mut faces: std::collections::HashMap<(u32, u32), Vec<usize>> = Default::default();
    for (k, t) in m.triangles.iter().enumerate() {
        let centroid = t.iter().map(|&i| m.positions[i as usize]).sum::<Vec3>() / 3.0;
        if !keep(centroid) {
            continue;
        }
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            faces.entry((a.min(b), a.max(b))).or_default().push(k);
        }
    }
    let angles: Vec<f64> = faces
        .values()
        .filter(|f| f.len() == 2)
        .map(|f| (normal(&m.triangles[f[0]]), normal(&m.triangles[f[1]])))
        .filter(|(a, b)| *a != Vec3::ZERO && *b != Vec3::ZERO)
        .map(|(a, b)| (a.dot(b).clamp(-1.0, 1.0) as f64).acos())
        .collect();
    assert!(angles.len() > 100, "only {} edges to judge", angles.len());
    angles.iter().sum::<f64>() / angles.len() as f64
}

#[test]
fn taubin_smoothing_flattens_the_particle_bumps_and_keeps_the_volume() {
    // A tank of water settling: its particles are no longer on a lattice, so c_S ripples at
    // the particle spacing and the flat top of the raw surface is bumpy.
    let s = settling_tank(200);
    let fluid = s.fluid;
    let (lo, hi) = (s.container.min, s.container.max);
    let level = fluid.particles.highest().y;
    let mut mesher = SurfaceMesher::for_fluid(&fluid);
    let (mut raw, mut smooth) = (SurfaceMesh::default(), SurfaceMesh::default());
    mesher.mesh(&fluid, &mut raw);
    mesher.smoothing = 5;
    mesher.mesh(&fluid, &mut smooth);
    assert_eq!(
        raw.triangles, smooth.triangles,
        "smoothing changed the topology"
    );
    assert!(smooth.open_edges().is_empty(), "the smoothed tank is open");
    // The top face away from its edges, where the exact surface is a plane.
    let h = fluid.kernels().h;
    let top = |c: Vec3| {
        c.y > level - h
            && (lo.x + 2.0 * h..hi.x - 2.0 * h).contains(&c.x)
            && (lo.z + 2.0 * h..hi.z - 2.0 * h).contains(&c.z)
    };
    let (r0, r1) = (roughness(&raw, top), roughness(&smooth, top));
    assert!(
        r1 < 0.5 * r0,
        "smoothing left a mean angle of {:.2}° between neighbouring triangles (raw {:.2}°)",
        r1.to_degrees(),
        r0.to_degrees()
    );
    let (v0, v1) = (raw.volume(), smooth.volume());
    println!(
        "top face roughness {:.2}° → {:.2}°, volume {v0:.6} → {v1:.6} m³",
        r0.to_degrees(),
        r1.to_degrees()
    );
    assert!(
        (v1 / v0 - 1.0).abs() < 0.015,
        "smoothing changed the volume from {v0:.6} to {v1:.6} m³"
    );
    let c = Vec3::new(0.5 * (lo.x + hi.x), 0.5 * level, 0.5 * (lo.z + hi.z));
    let outward = smooth
        .positions
        .iter()
        .zip(&smooth.normals)
        .filter(|(p, n)| (**p - c).dot(**n) > 0.0)
        .count();
    assert!(
        outward as f64 > 0.99 * smooth.positions.len() as f64,
        "{outward} of {} recomputed normals point outwards",
        smooth.positions.len()
    );
}
