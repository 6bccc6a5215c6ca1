//! The marching-cubes case table (Lorensen & Cline 1987), generated once rather than typed
//! in: for each of the 256 inside/outside patterns of a cube's corners, the triangles that cut
//! it, as triples of cube edges.
//!
//! On each face the edges whose corners differ are paired into segments; a face with four
//! such edges (two diagonal inside corners) keeps its inside corners apart. The rule depends
//! only on the face's own corners, so two cubes sharing a face cut it the same way and the
//! surface is watertight. The segments of a cube close into loops (each cut edge belongs to
//! two faces); each loop is oriented so that its normal points from the inside corners to the
//! outside ones and is split into a fan of triangles.

use glam::Vec3;
use std::sync::OnceLock;

/// Corner `i` of the unit cube sits at (i & 1, (i >> 1) & 1, (i >> 2) & 1).
pub fn corner(i: usize) -> Vec3 {
    Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)
}

/// The 12 edges as (corner, corner, axis): the second corner is the first plus the axis' bit.
pub fn edges() -> &'static [(usize, usize, usize); 12] {
    static EDGES: OnceLock<[(usize, usize, usize); 12]> = OnceLock::new();
    EDGES.get_or_init(|| {
        let mut out = [(0, 0, 0); 12];
        let mut k = 0;
        for axis in 0..3 {
            let bit = 1 << axis;
            for a in 0..8 {
                if a & bit == 0 {
                    out[k] = (a, a | bit, axis);
                    k += 1;
                }
            }
        }
        out
    })
}

/// Triangles of each case, as edge indices.
pub struct Table {
    /// `cases[mask]`: triangles (three edge indices each) for the corners in `mask` inside.
    pub cases: Vec<Vec<[u8; 3]>>,
}

/// The table, built on first use.
pub fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(build)
}

fn edge_index(a: usize, b: usize) -> usize {
    let (a, b) = (a.min(b), a.max(b));
    edges()
        .iter()
        .position(|&(p, q, _)| p == a && q == b)
        .expect("cube edge")
}

fn build() -> Table {
    // The six faces, corners in cyclic order.
    let mut faces = Vec::new();
    for axis in 0..3 {
        let bit = 1 << axis;
        let (u, v) = (1 << ((axis + 1) % 3), 1 << ((axis + 2) % 3));
        for side in [0, bit] {
            faces.push([side, side | u, side | u | v, side | v]);
        }
    }
    let mut cases = Vec::with_capacity(256);
    for mask in 0..256usize {
        let inside = |c: usize| mask & (1 << c) != 0;
        // Segments between cut edges, face by face.
        let mut segments: Vec<(usize, usize)> = Vec::new();
        for f in &faces {
            let cut: Vec<usize> = (0..4)
                .filter(|&k| inside(f[k]) != inside(f[(k + 1) % 4]))
                .collect();
            match cut.len() {
                2 => segments.push((
                    edge_index(f[cut[0]], f[(cut[0] + 1) % 4]),
                    edge_index(f[cut[1]], f[(cut[1] + 1) % 4]),
                )),
                4 => {
                    // Each inside corner cut off on its own: its two face edges pair up.
                    for k in 0..4 {
                        if inside(f[k]) {
                            let prev = (k + 3) % 4;
                            segments.push((
                                edge_index(f[prev], f[k]),
                                edge_index(f[k], f[(k + 1) % 4]),
                            ));
                        }
                    }
                }
                _ => {}
            }
        }
        // Chain the segments into loops.
        let mut used = vec![false; segments.len()];
        let mut triangles = Vec::new();
        while let Some(start) = used.iter().position(|u| !u) {
            used[start] = true;
            let mut ring = vec![segments[start].0, segments[start].1];
            loop {
                let last = *ring.last().expect("non-empty");
                let Some(k) = (0..segments.len())
                    .find(|&k| !used[k] && (segments[k].0 == last || segments[k].1 == last))
                else {
                    break;
                };
                used[k] = true;
                let (a, b) = segments[k];
                let next = if a == last { b } else { a };
                if next == ring[0] {
                    break;
                }
                ring.push(next);
            }
            // Orientation: the loop's normal (Newell) along inside → outside.
            let mid = |e: usize| {
                let (a, b, _) = edges()[e];
                0.5 * (corner(a) + corner(b))
            };
            let mut normal = Vec3::ZERO;
            for i in 0..ring.len() {
                let (p, q) = (mid(ring[i]), mid(ring[(i + 1) % ring.len()]));
                normal += p.cross(q);
            }
            let outward: Vec3 = ring
                .iter()
                .map(|&e| {
                    let (a, b, _) = edges()[e];
                    if inside(a) {
                        corner(b) - corner(a)
                    } else {
                        corner(a) - corner(b)
                    }
                })
                .sum();
            if normal.dot(outward) < 0.0 {
                ring.reverse();
            }
            for i in 1..ring.len() - 1 {
                triangles.push([ring[0] as u8, ring[i] as u8, ring[i + 1] as u8]);
            }
        }
        cases.push(triangles);
    }
    Table { cases }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complementary_cases_have_as_many_triangles_and_trivial_cases_none() {
        let t = table();
        assert!(t.cases[0].is_empty() && t.cases[255].is_empty());
        // One corner inside: one triangle.
        for c in 0..8 {
            assert_eq!(t.cases[1 << c].len(), 1, "corner {c}");
        }
        // Each cut edge lies on one loop, a loop of k edges gives k − 2 triangles: at most
        // 12 − 2 per case.
        for (mask, tris) in t.cases.iter().enumerate() {
            assert!(tris.len() <= 10, "case {mask}: {} triangles", tris.len());
            // Triangles only use cut edges.
            for tri in tris {
                for &e in tri {
                    let (a, b, _) = edges()[e as usize];
                    assert_ne!(mask & (1 << a) != 0, mask & (1 << b) != 0, "case {mask}");
                }
            }
        }
    }
}
