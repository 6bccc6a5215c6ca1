//! Buoyancy that converges (issue 12): pairs of floating bodies, a quarter and three quarters
//! of their displacement in mass, against Archimedes under every pressure solver, measured by
//! the difference of their heights (no free-surface estimate: `tidepool::bench::buoyancy`). The
//! full study (four shapes, 2.5, 5 and 10 spacings) is `tidepool bench buoyancy`, recorded in
//! docs/journal/2026-12-13-benchmarks.md; these are its cases at game resolution.

use tidepool::bench::buoyancy::{BodyKind, BuoyancyTimes, float_pair, solvers};

/// Floats `cases` (shape, size in spacings, tolerance in per cent) with solver `name`, long
/// enough for the pairs to come to rest ([`BuoyancyTimes::converged`]).
fn check(name: &str, cases: &[(BodyKind, f32, f32)]) {
    check_still(name, cases, 0.02);
}

/// [`check`] with the pairs' vertical rms velocity held under `still` m/s.
fn check_still(name: &str, cases: &[(BodyKind, f32, f32)], still: f32) {
    let (_, params) = solvers()
        .into_iter()
        .find(|(n, _)| *n == name)
        .expect("a solver of the study");
    for &(kind, size, tolerance) in cases {
        let row = float_pair(name, &params, kind, size, BuoyancyTimes::converged())
            .unwrap_or_else(|e| panic!("{name} {kind:?} at {size} spacings: {e}"));
        eprintln!(
            "{name} {kind:?} {size}: Δz {:.2} mm against Archimedes {:.2} mm ({:.1} %), drift \
             {:+.2} mm/s",
            row.measured * 1e3,
            row.expected * 1e3,
            row.error_pct(),
            row.drift * 1e3
        );
        assert!(
            row.error_pct() <= tolerance,
            "{name}: a {} of {size} spacings: height difference of the 0.25 and 0.75 ρ0 pair \
             {:.2} mm, Archimedes {:.2} mm: {:.1} % off, at most {tolerance} %",
            kind.name(),
            row.measured * 1e3,
            row.expected * 1e3,
            row.error_pct()
        );
        assert!(
            row.rms_velocity < still,
            "{name}: the {} pair still moves at {:.1} mm/s rms (at most {:.0}): not afloat at rest",
            kind.name(),
            row.rms_velocity * 1e3,
            still * 1e3
        );
        // Settled: Δz no longer creeping (the heavy bodies sank by 0.3-0.6 mm/s in the
        // study's old 1.5-2.5 s window; 0.5 mm/s at most from 4 s on).
        assert!(
            row.drift.abs() < 1e-3,
            "{name}: the {} pair's Δz still changes by {:+.2} mm/s: not settled",
            kind.name(),
            row.drift * 1e3
        );
    }
}

// The goal is ≤ 10 % at 2.5 spacings and ≤ 5 % from 5 up. Settled (6 s afloat), with
// the curved bodies' solid maps and the other free bodies' tabulated samples, and water under
// the heavy body twice its size deep, every row of the study at 2.5 and 5 spacings meets it
// under every solver (docs/journal/2026-12-13-benchmarks.md "Buoyancy"). With the water under
// it as deep as the body, DFSPH's boxes with its default poly6 gradient were 3-6 % off at every
// size from 4 to 10 spacings, of either sign: between a level bottom and the floor a layer of
// that depth held the body by more or less than its pressure. Its small bodies' rows move by ±2
// points with details of the boundary (its ball of 2.5: 10.1 % through the samples themselves,
// 8.5 % through their map at h/12, 12.1 % at h/8). The balls here are on their solid maps
// except under DFSPH's poly6 gradient.

#[test]
fn balls_and_cubes_float_by_archimedes_under_muller2003() {
    check(
        "Muller2003",
        &[
            (BodyKind::Ball, 2.5, 10.0),
            (BodyKind::Cube, 2.5, 10.0),
            (BodyKind::Ball, 5.0, 5.0),
        ],
    );
}

#[test]
fn balls_and_capsules_float_by_archimedes_under_tait() {
    check(
        "Tait",
        &[
            (BodyKind::Ball, 2.5, 10.0),
            (BodyKind::Capsule, 2.5, 10.0),
            (BodyKind::Ball, 5.0, 5.0),
        ],
    );
}

#[test]
fn balls_cubes_and_hulls_float_by_archimedes_under_dfsph() {
    check(
        "Dfsph",
        &[
            (BodyKind::Ball, 2.5, 10.0),
            (BodyKind::Cube, 5.0, 5.0),
            (BodyKind::Hull, 5.0, 5.0),
        ],
    );
}

/// DFSPH with the poly6 pair gradient, on which the balls keep their samples.
#[test]
fn balls_float_by_archimedes_under_dfsph_with_the_poly6_gradient() {
    check(
        "DfsphPoly6",
        &[(BodyKind::Ball, 2.5, 10.0), (BodyKind::Ball, 5.0, 5.0)],
    );
}

/// The play scenes' setting (DFSPH at 0.2 %, Courant number 0.6, steps up to 10 ms): what a
/// player sees float. Its solves stop at a looser density error than the other rows', which
/// leaves the light bodies of 5 spacings bobbing by about a millimetre (15-20 mm/s rms; at
/// 0.3 % 26 mm/s, at 0.1 % 15), at the same mean height.
#[test]
fn balls_cubes_and_capsules_float_by_archimedes_at_the_play_setting() {
    check_still(
        "Play",
        &[
            (BodyKind::Ball, 2.5, 10.0),
            (BodyKind::Cube, 2.5, 10.0),
            (BodyKind::Capsule, 2.5, 10.0),
            (BodyKind::Ball, 5.0, 5.0),
            (BodyKind::Cube, 5.0, 5.0),
            (BodyKind::Capsule, 5.0, 5.0),
        ],
        0.03,
    );
}

#[test]
fn balls_cubes_and_hulls_float_by_archimedes_under_pbf() {
    check(
        "Pbf",
        &[
            (BodyKind::Ball, 2.5, 10.0),
            (BodyKind::Cube, 2.5, 10.0),
            // Until the safety net forgave a moving mesh a particle just behind its face,
            // this hull's particles went into its cavity and it left the pool in 0.1 s.
            (BodyKind::Hull, 5.0, 5.0),
        ],
    );
}
