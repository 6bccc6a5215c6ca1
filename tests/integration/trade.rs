//! The speed-versus-accuracy sweep (`tidepool bench trade`): its measurements order the
//! settings as physics says (stiffer or tighter is more accurate), its CSV keeps its columns,
//! and the reference run of the front comparison compares to itself exactly.

use tidepool::bench::trade::{self, TradeConfig, TradeScene};

#[test]
fn the_trade_sweep_orders_each_solvers_settings_by_accuracy() {
    // 1000 particles, as `--quick`: a tank of 400 (7 particles wide, mostly within h of a
    // wall) did not resolve DFSPH's tolerance (0.05 % compressed 0.15-0.18 %, 0.5 %
    // 0.21-0.26 %, moving with the step controller's history); 1000 separate them 3 ×.
    let config = TradeConfig {
        particles: 1000,
        tank_seconds: 0.4,
        dam_seconds: 0.2,
        spacing_sweep: false,
    };
    let settings = trade::settings(&TradeConfig::quick());
    let mut rows = Vec::new();
    for s in &settings {
        for scene in [TradeScene::RestingTank, TradeScene::DamBreak] {
            rows.push(trade::run_one(scene, s, &config).expect("a valid setting runs"));
        }
    }
    trade::compare_fronts(&mut rows);
    assert_eq!(rows.len(), 2 * settings.len());
    // Within each solver, on the resting tank, the accurate end of its knob compresses less.
    let compression = |solver: &str, knob: &str, value: &str| {
        rows.iter()
            .find(|r| {
                r.scene == TradeScene::RestingTank
                    && r.solver == solver
                    && r.knob == knob
                    && r.value == value
            })
            .unwrap_or_else(|| panic!("no row {solver} {knob}={value}"))
            .compression_mean_pct
    };
    for (solver, knob, loose, tight) in [
        ("Muller2003", "gas_constant", "400", "3200"),
        ("Tait", "speed_of_sound", "15", "30"),
        ("Dfsph", "density_tolerance_pct", "0.5", "0.05"),
        ("Pbf", "iterations", "4", "12"),
    ] {
        let (l, t) = (
            compression(solver, knob, loose),
            compression(solver, knob, tight),
        );
        assert!(
            t < 0.8 * l,
            "{solver}: {knob}={tight} compresses {t:.3} %, not clearly less than {knob}={loose}'s {l:.3} %"
        );
    }
    for r in &rows {
        assert!(
            r.wall_per_sim_second.is_finite() && r.wall_per_sim_second > 0.0,
            "{r:?}"
        );
        assert_eq!(r.warnings, 0, "{} {}={}: warned", r.solver, r.knob, r.value);
    }
    // The reference dam break (DFSPH's tightest tolerance) has front error 0; the others a
    // finite one below the column width.
    let reference = trade::reference_index(&rows).expect("a dam-break row");
    assert_eq!(rows[reference].solver, "Dfsph");
    assert_eq!(rows[reference].front_error_pct, Some(0.0));
    for r in rows.iter().filter(|r| r.scene == TradeScene::DamBreak) {
        let e = r.front_error_pct.expect("every dam break is compared");
        assert!((0.0..100.0).contains(&e), "{} front error {e} %", r.solver);
    }
    // The CSV: the header contract, one line per row, a Pareto front per scene.
    let csv = trade::csv(&rows);
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(trade::CSV_HEADER));
    let body: Vec<&str> = lines.collect();
    assert_eq!(body.len(), rows.len());
    let columns = trade::CSV_HEADER.split(',').count();
    for line in &body {
        assert_eq!(line.split(',').count(), columns, "{line}");
    }
    for scene in ["resting_tank", "dam_break"] {
        let on_front = body
            .iter()
            .filter(|l| l.starts_with(scene) && l.ends_with(",1"))
            .count();
        assert!(on_front >= 1, "{scene}: no row on the Pareto front");
    }
    let svg = trade::svg(&rows);
    assert_eq!(
        svg.matches("<circle").count(),
        rows.len() + 2 * 4,
        "a dot per run and a legend dot per solver in each panel"
    );
}
