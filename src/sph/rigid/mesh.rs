//! The signed closest-point query of closed triangle meshes (the safety net's inside test).

use glam::Vec3;
use rustc_hash::FxHashMap;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};

/// Exact closest-point queries on a closed triangle mesh, for the safety net: triangles
/// bucketed in a uniform grid, and the angle-weighted pseudo-normals of faces, edges and
/// vertices, whose sign tells inside from outside at any closest feature (Bærentzen & Aanæs
/// 2005, "Signed distance computation using the angle weighted pseudonormal").
#[derive(Clone, Debug)]
pub struct MeshQuery {
    /// Which mesh this is, for the [`NearestCache`]s of its queries (unique per
    /// construction; a clone is the same mesh). Not part of equality.
    id: u64,
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    face_normal: Vec<Vec3>,
    /// Per triangle, the pseudo-normal of its edge k (from vertex k to k + 1), unit length:
    /// read by index, where a table keyed by the edge's vertices cost the safety net a hash
    /// a query at an edge (a glass's wall is all long thin facets).
    edge_normal: Vec<[Vec3; 3]>,
    vertex_normal: Vec<Vec3>,
    /// Each triangle's bounding sphere (centroid, radius): with its plane, a lower bound of
    /// its distance that lets a query skip the exact test.
    bound: Vec<(Vec3, f32)>,
    /// The triangles within the cell size (h) of each cell's points.
    cells: Buckets,
    /// The same in cells of a quarter of that: the safety net's points lie on or just
    /// behind the surface, and a fine cell lists a few triangles where a coarse one lists
    /// every facet of a glass's wall within 1.9 h (its query cost ~1 µs). None for a mesh
    /// so large that they would number more than [`FINE_CELLS_MAX`].
    fine: Option<Buckets>,
}

impl PartialEq for MeshQuery {
    fn eq(&self, other: &Self) -> bool {
        self.vertices == other.vertices
            && self.triangles == other.triangles
            && self.face_normal == other.face_normal
            && self.edge_normal == other.edge_normal
            && self.vertex_normal == other.vertex_normal
            && self.bound == other.bound
            && self.cells == other.cells
            && self.fine == other.fine
    }
}

/// The next [`MeshQuery::id`].
static NEXT_MESH_ID: AtomicU64 = AtomicU64::new(1);

/// What a [`MeshQuery::closest_cached`] query leaves for the next one near it: the point it
/// was asked at, the triangle it found, and a lower bound of the distance from that point to
/// every other triangle of the mesh. A later query at a point `moved` from there whose
/// distance to that triangle is less than `clear − moved` has it as its unique nearest of all
/// triangles (every other is at least that far: a distance to a set changes no faster than
/// the point), so the answer is that triangle's closest point and pseudo-normal, exactly what
/// the full query gives, without the cells' lookup (the safety net's queries of the layer
/// that rests on a glass each step missed the caches on the cells' table and lists).
/// It is a fact of the mesh's space, not of a particle: an entry found at another particle's
/// index is only less likely to hold (the solver moves the entries with the cell sort,
/// `BoundarySet::follow`, so that each particle finds its own).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NearestCache {
    mesh: u64,
    point: Vec3,
    clear: f32,
    triangle: u32,
}

/// A query's answer: squared distance, closest point, pseudo-normal, triangle.
type Nearest = (f32, Vec3, Vec3, u32);

/// The most fine cells a [`MeshQuery`] builds (about 16 for each coarse one; 40 MB at most):
/// a larger mesh (a terrain, a pool of many square metres) answers from its coarse cells.
pub const FINE_CELLS_MAX: usize = 1 << 20;

/// Triangles bucketed in a uniform grid: each cell lists the triangles with a point within
/// the cell size of one of its points, nearest to the cell's centre first (so that the best
/// found early prunes the rest).
#[derive(Clone, Debug, PartialEq)]
struct Buckets {
    cell: f32,
    /// Per cell, its range in `items` (FxHash: a safety-net query looks up one or two
    /// cells and needs no defence against chosen keys; no gain measured through the noise
    /// of `bench colliders`).
    ranges: FxHashMap<[i32; 3], (u32, u32)>,
    items: Vec<u32>,
}

impl Buckets {
    fn new(vertices: &[Vec3], triangles: &[[u32; 3]], cell: f32) -> Self {
        let mut reached: HashMap<[i32; 3], Vec<(f32, u32)>> = HashMap::new();
        // Only the cells with a point within `cell` of the triangle: a cell whose centre is
        // farther than cell (1 + √3/2) has none. (The bounding box alone listed every
        // triangle of a glass's bottom fan in each cell near its centre.)
        let reach = cell * (1.0 + 0.5 * 3f32.sqrt());
        for (t, tri) in triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| vertices[i as usize]);
            let lo = Self::key(a.min(b).min(c) - Vec3::splat(cell), cell);
            let hi = Self::key(a.max(b).max(c) + Vec3::splat(cell), cell);
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        let centre = (Vec3::new(x as f32, y as f32, z as f32) + 0.5) * cell;
                        let (q, _) = closest_on_triangle(centre, a, b, c);
                        let d2 = (q - centre).length_squared();
                        if d2 <= reach * reach {
                            reached.entry([x, y, z]).or_default().push((d2, t as u32));
                        }
                    }
                }
            }
        }
        let mut keys: Vec<[i32; 3]> = reached.keys().copied().collect();
        keys.sort_unstable();
        let mut ranges = FxHashMap::with_capacity_and_hasher(keys.len(), Default::default());
        let mut items = Vec::new();
        for k in keys {
            let mut list = reached.remove(&k).unwrap_or_default();
            list.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            ranges.insert(k, (items.len() as u32, list.len() as u32));
            items.extend(list.into_iter().map(|(_, t)| t));
        }
        Self {
            cell,
            ranges,
            items,
        }
    }

    #[inline]
    fn key(p: Vec3, cell: f32) -> [i32; 3] {
        (p / cell).floor().as_ivec3().to_array()
    }

    /// The triangles within the cell size of `p` (and maybe some farther), `None` if none.
    #[inline]
    fn near(&self, p: Vec3) -> Option<&[u32]> {
        let &(start, len) = self.ranges.get(&Self::key(p, self.cell))?;
        Some(&self.items[start as usize..(start + len) as usize])
    }
}

impl MeshQuery {
    /// The query structure for a mesh; triangles within `cell` of a point are found by one
    /// lookup.
    pub fn new(vertices: &[Vec3], triangles: &[[u32; 3]], cell: f32) -> Self {
        let mut face_normal = Vec::with_capacity(triangles.len());
        let mut edge_sum: HashMap<(u32, u32), Vec3> = HashMap::new();
        let mut vertex_normal = vec![Vec3::ZERO; vertices.len()];
        let mut bound = Vec::with_capacity(triangles.len());
        let cells = Buckets::new(vertices, triangles, cell);
        // A quarter of the size: about 16 times as many cells (as many layers of them).
        let fine = (cells.ranges.len() * 16 <= FINE_CELLS_MAX)
            .then(|| Buckets::new(vertices, triangles, 0.25 * cell));
        for tri in triangles {
            let [a, b, c] = tri.map(|i| vertices[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            face_normal.push(n);
            let centroid = (a + b + c) / 3.0;
            let radius = [a, b, c]
                .iter()
                .map(|v| (*v - centroid).length())
                .fold(0.0, f32::max);
            bound.push((centroid, radius));
            for k in 0..3 {
                let (i, j, l) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                *edge_sum.entry((i.min(j), i.max(j))).or_default() += n;
                let (p, q, r) = (
                    vertices[i as usize],
                    vertices[j as usize],
                    vertices[l as usize],
                );
                let angle = (q - p)
                    .normalize_or_zero()
                    .dot((r - p).normalize_or_zero())
                    .clamp(-1.0, 1.0)
                    .acos();
                vertex_normal[i as usize] += n * angle;
            }
        }
        let edge_normal = triangles
            .iter()
            .zip(&face_normal)
            .map(|(tri, n)| {
                std::array::from_fn(|k| {
                    let (i, j) = (tri[k], tri[(k + 1) % 3]);
                    edge_sum[&(i.min(j), i.max(j))].normalize_or(*n)
                })
            })
            .collect();
        Self {
            id: NEXT_MESH_ID.fetch_add(1, Ordering::Relaxed),
            vertices: vertices.to_vec(),
            triangles: triangles.to_vec(),
            face_normal,
            edge_normal,
            vertex_normal,
            bound,
            cells,
            fine,
        }
    }

    /// The point of the mesh nearest to `p` among the triangles within the cell size whose
    /// plane `from` is not behind (so that the far side of a thin wall is never chosen), and
    /// the pseudo-normal of its feature; `None` if no triangle qualifies.
    pub fn closest(&self, p: Vec3, from: Vec3) -> Option<(Vec3, Vec3)> {
        self.closest_within(p, from, 1e-4)
    }

    /// [`MeshQuery::closest`], with `from` allowed to lie up to `slack` cells (h) behind a
    /// face's plane. For a moving mesh: the safety net put a particle on the surface a step
    /// ago and the mesh's pose has moved on since by a little more or less than its velocity
    /// says (a damped, clamped or predicted body; rounding), so the particle's last position
    /// seen from the new pose lies just behind the face it came through. A strict test then
    /// skipped that face and chose the far side of the wall: a floating hull's particles went
    /// into its cavity and the hull blew up (`tidepool bench buoyancy`). 1 % of h forgives it
    /// and still tells apart the two faces of any wall thicker than that.
    pub fn closest_within(&self, p: Vec3, from: Vec3, slack: f32) -> Option<(Vec3, Vec3)> {
        self.nearest_within(p, from, slack)
            .map(|(_, q, n, _)| (q, n))
    }

    /// [`MeshQuery::closest_within`] that first tries what `cache` holds from an earlier query
    /// near `p` and leaves this one's there (see [`NearestCache`]); the same answer.
    pub fn closest_cached(
        &self,
        p: Vec3,
        from: Vec3,
        slack: f32,
        cache: &mut NearestCache,
    ) -> Option<(Vec3, Vec3)> {
        let tolerance = slack * self.cells.cell;
        if cache.mesh == self.id {
            let t = cache.triangle;
            let tri = self.triangles[t as usize];
            let [a, b, c] = tri.map(|i| self.vertices[i as usize]);
            let n = self.face_normal[t as usize];
            let reach = cache.clear - (p - cache.point).length();
            // The triangle must also qualify from `from`, as in `nearest_in`.
            if reach > 0.0 && (from - a).dot(n) >= -tolerance {
                let (q, feature) = closest_on_triangle(p, a, b, c);
                if (p - q).length_squared() < reach * reach {
                    return Some((q, self.pseudo_normal(t, feature)));
                }
            }
        }
        let found = self.nearest_within(p, from, slack);
        *cache = match found {
            Some((_, _, _, t)) => NearestCache {
                mesh: self.id,
                point: p,
                clear: self.others_at_least(p, t),
                triangle: t,
            },
            None => NearestCache::default(),
        };
        found.map(|(_, q, n, _)| (q, n))
    }

    /// A lower bound of the distance from `p` to every triangle but `t`: the nearest of the
    /// others in the finest cell of `p` (which lists every triangle within its size), at
    /// most that size.
    fn others_at_least(&self, p: Vec3, t: u32) -> f32 {
        let buckets = self.fine.as_ref().unwrap_or(&self.cells);
        let Some(list) = buckets.near(p) else {
            return buckets.cell;
        };
        let mut best = buckets.cell * buckets.cell;
        for &u in list {
            if u == t {
                continue;
            }
            let tri = self.triangles[u as usize];
            let a = self.vertices[tri[0] as usize];
            if best <= self.lower_bound2(u, p, a, self.face_normal[u as usize]) {
                continue;
            }
            let [b, c] = [tri[1], tri[2]].map(|i| self.vertices[i as usize]);
            best = best.min((p - closest_on_triangle(p, a, b, c).0).length_squared());
        }
        best.sqrt()
    }

    /// [`MeshQuery::closest_within`] with the squared distance and the triangle.
    fn nearest_within(&self, p: Vec3, from: Vec3, slack: f32) -> Option<Nearest> {
        let tolerance = slack * self.cells.cell;
        // A fine cell lists every triangle within its size of `p`: a nearest one within
        // that is the nearest of all.
        let fine = self.fine.as_ref().and_then(|fine| {
            let list = fine.near(p)?;
            Some((fine.cell, self.nearest_in(list, p, from, tolerance, None)?))
        });
        match fine {
            Some((cell, found)) if found.0 <= cell * cell => Some(found),
            _ => self.nearest_in(
                self.cells.near(p)?,
                p,
                from,
                tolerance,
                fine.map(|(_, found)| found),
            ),
        }
    }

    /// The nearest of the triangles `list` whose plane `from` is at most `tolerance` behind,
    /// if nearer than `best`: its squared distance, point and pseudo-normal.
    #[inline]
    fn nearest_in(
        &self,
        list: &[u32],
        p: Vec3,
        from: Vec3,
        tolerance: f32,
        mut best: Option<Nearest>,
    ) -> Option<Nearest> {
        for &t in list {
            let tri = self.triangles[t as usize];
            let [a, b, c] = tri.map(|i| self.vertices[i as usize]);
            let n = self.face_normal[t as usize];
            if n == Vec3::ZERO || (from - a).dot(n) < -tolerance {
                continue;
            }
            if best.is_some_and(|(b2, ..)| b2 <= self.lower_bound2(t, p, a, n)) {
                continue;
            }
            let (q, feature) = closest_on_triangle(p, a, b, c);
            let d2 = (p - q).length_squared();
            if best.is_some_and(|(b2, ..)| b2 <= d2) {
                continue;
            }
            best = Some((d2, q, self.pseudo_normal(t, feature), t));
        }
        best
    }

    /// The angle-weighted pseudo-normal of triangle `t`'s closest `feature`, unit length.
    fn pseudo_normal(&self, t: u32, feature: Feature) -> Vec3 {
        let tri = self.triangles[t as usize];
        let n = self.face_normal[t as usize];
        match feature {
            Feature::Face => n.normalize_or(n),
            Feature::Edge(k) => self.edge_normal[t as usize][k],
            Feature::Vertex(k) => self.vertex_normal[tri[k] as usize].normalize_or(n),
        }
    }

    /// [`MeshQuery::closest_within`] by testing every triangle within the cell size in index
    /// order, without the cells' order or the pruning (its reference, for tests).
    #[cfg(test)]
    fn closest_within_brute_force(&self, p: Vec3, from: Vec3, slack: f32) -> Option<(Vec3, Vec3)> {
        let tolerance = slack * self.cells.cell;
        let mut best: Option<(f32, Vec3, Vec3)> = None;
        for (t, tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| self.vertices[i as usize]);
            let n = self.face_normal[t];
            if n == Vec3::ZERO || (from - a).dot(n) < -tolerance {
                continue;
            }
            let (q, feature) = closest_on_triangle(p, a, b, c);
            let d2 = (p - q).length_squared();
            if d2 <= self.cells.cell * self.cells.cell && best.is_none_or(|(b2, _, _)| d2 < b2) {
                best = Some((d2, q, self.pseudo_normal(t as u32, feature)));
            }
        }
        best.map(|(_, q, n)| (q, n))
    }

    /// A lower bound of the squared distance from `p` to triangle `t` (vertex `a`, normal
    /// `n`): the larger of its plane's distance and its bounding sphere's.
    #[inline]
    fn lower_bound2(&self, t: u32, p: Vec3, a: Vec3, n: Vec3) -> f32 {
        let (centre, radius) = self.bound[t as usize];
        let plane = (p - a).dot(n).abs();
        let sphere = ((p - centre).length() - radius).max(0.0);
        let d = plane.max(sphere);
        d * d
    }

    /// The signed distance from `p` to the mesh (positive outside, by the pseudo-normal of
    /// the nearest feature: Bærentzen & Aanæs 2005) and the unit direction in which it grows
    /// (away from the nearest point outside, towards it inside; the pseudo-normal on the
    /// surface); `None` if no triangle is within the cell size.
    pub fn signed_distance(&self, p: Vec3) -> Option<(f32, Vec3)> {
        let (d2, q, n, _) = self.nearest_within(p, p, f32::INFINITY)?;
        let d = d2.sqrt();
        let outside = (p - q).dot(n) >= 0.0;
        let sign = if outside { 1.0 } else { -1.0 };
        let dir = if d > 1e-6 * self.cells.cell {
            (p - q) / d * sign
        } else {
            n
        };
        Some((sign * d, dir))
    }

    /// The distance from `p` to the nearest triangle within the cell size, `None` if there is
    /// none (then it is farther than the cell size).
    pub fn distance(&self, p: Vec3) -> Option<f32> {
        let list = self.cells.near(p)?;
        let mut best: Option<f32> = None;
        for &t in list {
            let tri = self.triangles[t as usize];
            let a = self.vertices[tri[0] as usize];
            let n = self.face_normal[t as usize];
            if best.is_some_and(|b2| b2 <= self.lower_bound2(t, p, a, n)) {
                continue;
            }
            let [b, c] = [tri[1], tri[2]].map(|i| self.vertices[i as usize]);
            let d2 = (p - closest_on_triangle(p, a, b, c).0).length_squared();
            if best.is_none_or(|b2| d2 < b2) {
                best = Some(d2);
            }
        }
        best.map(f32::sqrt)
    }

    /// The distance from `p` to the nearest triangle by testing every one (the reference of
    /// the bucketed [`MeshQuery::distance`], for tests).
    pub fn distance_brute_force(&self, p: Vec3) -> f32 {
        self.triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|i| self.vertices[i as usize]);
                (p - closest_on_triangle(p, a, b, c).0).length()
            })
            .fold(f32::INFINITY, f32::min)
    }
}

/// Where on a triangle the closest point lies.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Feature {
    Face,
    /// Edge k: from vertex k to vertex k + 1.
    Edge(usize),
    Vertex(usize),
}

/// The closest point of triangle abc to p, and its feature (Ericson 2005, "Real-Time
/// Collision Detection", 5.1.5).
fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (a + ab * v + ac * w, Feature::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cell size (h) of the test queries.
    const H: f32 = 0.04;

    /// A mesh glass (a floor fan of 48 slivers, walls 2 cm thick), its query with cell `h`,
    /// and its bounds grown by 1.5 h.
    fn glass_query(h: f32) -> (MeshQuery, Vec3, Vec3) {
        let shape = crate::sph::rigid::Shape::glass(0.12, 0.2, 0.02, 48).unwrap();
        let crate::sph::rigid::Shape::TriMesh {
            vertices,
            triangles,
        } = &shape
        else {
            panic!("the glass is a triangle mesh");
        };
        let (lo, hi) = vertices
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        let grow = Vec3::splat(1.5 * h);
        (MeshQuery::new(vertices, triangles, h), lo - grow, hi + grow)
    }

    /// A fixed pseudo-random sequence in [0, 1) (a linear congruential generator).
    fn uniform(mut seed: u32) -> impl FnMut() -> f32 {
        move || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        }
    }

    /// Asserts that the query's answer `fast` (point, normal) at `p` judged from `from` is as
    /// near as the search of all triangles' `slow`, within 1e-6 m; whether their points or
    /// normals differ all the same (two features equally near, to rounding).
    fn differs_at_a_tie(p: Vec3, from: Vec3, fast: (Vec3, Vec3), slow: (Vec3, Vec3)) -> bool {
        let ((qf, nf), (q, n)) = (fast, slow);
        let (df, d) = ((qf - p).length(), (q - p).length());
        assert!(
            (df - d).abs() < 1e-6,
            "at {p} from {from}: {qf} ({df} m) by the cells, {q} ({d} m) by all"
        );
        (qf - q).length() > 1e-6 || (nf - n).length() > 1e-4
    }

    /// The bucketed query finds what testing every triangle finds: the distance from 20 000
    /// points in and around a mesh glass (a floor fan of 48 slivers, walls 2 cm thick)
    /// within 1e-6 m wherever a triangle is within the cell size, and nothing nearer than
    /// that elsewhere.
    #[test]
    fn the_bucketed_query_finds_the_nearest_triangle_as_a_search_of_all_does() {
        let (query, lo, hi) = glass_query(H);
        let h = H;
        let mut rand = uniform(7);
        let (mut within, mut beyond) = (0, 0);
        for _ in 0..20_000 {
            let p = lo + Vec3::new(rand(), rand(), rand()) * (hi - lo);
            let (fast, slow) = (query.distance(p), query.distance_brute_force(p));
            if slow <= h {
                let fast = fast.unwrap_or(f32::INFINITY);
                assert!(
                    (fast - slow).abs() < 1e-6,
                    "at {p}: {fast} bucketed, {slow} by all"
                );
                within += 1;
            } else {
                assert!(
                    fast.is_none_or(|d| d >= slow - 1e-6),
                    "at {p}: {fast:?} bucketed, {slow} by all"
                );
                beyond += 1;
            }
        }
        assert!(
            within > 5000 && beyond > 1000,
            "{within} within h, {beyond} beyond"
        );
    }

    /// A uniformly random point on a uniformly random triangle of `query`, and the triangle.
    fn point_on_a_face(query: &MeshQuery, rand: &mut impl FnMut() -> f32) -> (Vec3, usize) {
        let t = ((rand() * query.triangles.len() as f32) as usize).min(query.triangles.len() - 1);
        let [a, b, c] = query.triangles[t].map(|i| query.vertices[i as usize]);
        let (mut u, mut v) = (rand(), rand());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        (a + (b - a) * u + (c - a) * v, t)
    }

    /// Where the safety net asks (a particle on or just behind a face, answered from the
    /// fine cells): the query finds what testing every triangle finds, at 20 000 points
    /// within 2 mm of the glass's faces, each judged from a point just in front of its face.
    #[test]
    fn the_fine_cells_answer_points_at_the_surface_as_a_search_of_all_does() {
        let (query, _, _) = glass_query(H);
        let mut rand = uniform(13);
        let (mut found, mut apart) = (0, 0);
        for _ in 0..20_000 {
            let (on, t) = point_on_a_face(&query, &mut rand);
            let n = query.face_normal[t];
            let p = on - n * (0.002 * rand() - 0.0005);
            let from = on + n * 0.001;
            let slow = query.closest_within_brute_force(p, from, 0.01);
            let fast = query.closest_within(p, from, 0.01);
            let (Some((q, nq)), Some((qf, nf))) = (slow, fast) else {
                assert_eq!(
                    slow.is_some(),
                    fast.is_some(),
                    "at {p}: {fast:?} against {slow:?}"
                );
                continue;
            };
            found += 1;
            apart += usize::from(differs_at_a_tie(p, from, (qf, nf), (q, nq)));
        }
        assert!(found > 19_000, "{found} of 20 000 points found a face");
        assert!(
            apart * 100 <= found,
            "{apart} of {found} points or normals differ (more than ties can explain)"
        );
    }

    /// The cached query gives the full query's answer, bit for bit: 400 points near the
    /// glass's faces, each walking 100 steps of up to 0.1 mm (a resting layer moves ~0.02 mm a
    /// step), judged from where they were, each with its own cache and a shared one (what a
    /// particle finds at its index after the cell sort); half the walks start from an entry
    /// of another mesh, which must not be taken; most answers come from the cache.
    #[test]
    fn the_cached_query_answers_as_the_full_query_does() {
        let (query, _, _) = glass_query(H);
        let other = glass_query(H).0;
        let mut rand = uniform(17);
        let (mut asked, mut hits) = (0, 0);
        let mut shared = NearestCache::default();
        for walk in 0..400 {
            let (mut p, _) = point_on_a_face(&query, &mut rand);
            // Another mesh's entry is never taken for this one's (its triangle 0, claimed
            // nearest within a metre, would be the wrong answer almost everywhere).
            let mut own = if walk % 2 == 0 {
                NearestCache {
                    mesh: other.id,
                    point: p,
                    clear: 1.0,
                    triangle: 0,
                }
            } else {
                NearestCache::default()
            };
            for _ in 0..100 {
                let from = p;
                p += (Vec3::new(rand(), rand(), rand()) - 0.5) * 0.0002;
                let full = query.closest_within(p, from, 0.01);
                let before = own;
                let cached = query.closest_cached(p, from, 0.01, &mut own);
                assert_eq!(cached, full, "at {p} from {from} (its own cache)");
                hits += usize::from(before.mesh == query.id && own == before);
                let cached = query.closest_cached(p, from, 0.01, &mut shared);
                assert_eq!(cached, full, "at {p} from {from} (the shared cache)");
                asked += 1;
            }
        }
        assert!(
            hits * 3 > asked * 2,
            "{hits} of {asked} answers from the cache"
        );
    }

    /// A mesh too large for its fine cells (a 3 m box at h = 4 cm: ~100 000 coarse cells)
    /// builds none and answers from its coarse cells what a search of all triangles does.
    #[test]
    fn a_mesh_too_large_for_fine_cells_answers_from_its_coarse_ones() {
        let shape = crate::sph::rigid::Shape::box_mesh(Vec3::splat(1.5));
        let crate::sph::rigid::Shape::TriMesh {
            vertices,
            triangles,
        } = &shape
        else {
            panic!("a box mesh is a triangle mesh");
        };
        let query = MeshQuery::new(vertices, triangles, H);
        assert!(
            query.fine.is_none(),
            "{} coarse cells",
            query.cells.ranges.len()
        );
        let small = MeshQuery::new(
            &vertices.iter().map(|v| *v * 0.1).collect::<Vec<_>>(),
            triangles,
            H,
        );
        assert!(small.fine.is_some(), "a 30 cm box has fine cells");
        let mut rand = uniform(17);
        let mut compared = 0;
        for _ in 0..2000 {
            let p = (Vec3::new(rand(), rand(), rand()) - 0.5) * 3.1;
            let from = p * 0.99;
            let (fast, slow) = (
                query.closest_within(p, from, 0.01),
                query.closest_within_brute_force(p, from, 0.01),
            );
            // The reference looks within the cell size; the cells may find one farther.
            match (fast, slow) {
                (Some((qf, _)), Some((q, _))) => {
                    assert!(
                        ((qf - p).length() - (q - p).length()).abs() < 1e-5,
                        "at {p}: {qf} against {q}"
                    );
                    compared += 1;
                }
                (Some((qf, _)), None) => assert!((qf - p).length() > H, "at {p}: {qf}"),
                (None, None) => {}
                (None, Some(q)) => panic!("at {p}: none found, the reference {q:?}"),
            }
        }
        assert!(compared > 100, "{compared} points within h of the box");
    }

    /// The safety net's query (cells nearest first, triangles pruned by plane and bounding
    /// sphere) finds what testing every triangle finds, at 20 000 points around a glass, each
    /// judged from a point a little off it (as a particle's last position is): a point as
    /// near within 1e-6 m wherever the reference finds one within the cell size, and the
    /// same point and pseudo-normal but where two features tie (adjacent facets of the
    /// 48-sided wall, equally near to rounding: at most 0.1 % of the points).
    #[test]
    fn the_pruned_closest_point_query_agrees_with_a_search_of_all() {
        let (query, lo, hi) = glass_query(H);
        let mut rand = uniform(11);
        let (mut found, mut apart) = (0, 0);
        for _ in 0..20_000 {
            let p = lo + Vec3::new(rand(), rand(), rand()) * (hi - lo);
            let from = p + (Vec3::new(rand(), rand(), rand()) - 0.5) * 0.004;
            let fast = query.closest_within(p, from, 0.01);
            let Some((q, n)) = query.closest_within_brute_force(p, from, 0.01) else {
                continue;
            };
            let (qf, nf) = fast.unwrap_or_else(|| panic!("at {p}: none found, the reference {q}"));
            found += 1;
            apart += usize::from(differs_at_a_tie(p, from, (qf, nf), (q, n)));
        }
        assert!(found > 5000, "{found} points with a triangle within h");
        assert!(
            apart * 1000 <= found,
            "{apart} of {found} points or normals differ (more than ties can explain)"
        );
        println!("{apart} of {found} points or normals at a tie");
    }
}
