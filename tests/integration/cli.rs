//! The `tidepool` binary: `run` writes the frames and summary it promises, `check` refuses
//! malformed scenes with their line numbers, every error is one line.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tidepool(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tidepool"))
        .args(args)
        // No test opens a window: `play` must say it has no display, not crash.
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the tidepool binary runs")
}

/// Reads `"key":number` from a flat JSON object.
fn field(json: &str, key: &str) -> f64 {
    let pat = format!("\"{key}\":");
    let start = json
        .find(&pat)
        .unwrap_or_else(|| panic!("no `{key}` in {json}"))
        + pat.len();
    let rest = &json[start..];
    let end = rest.find([',', '}']).unwrap();
    rest[..end]
        .trim()
        .parse()
        .unwrap_or_else(|_| panic!("`{key}` is not a number in {json}"))
}

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn read_csv(path: &Path) -> (String, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default().to_string();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

#[test]
fn run_writes_frames_with_the_promised_headers_and_rows() {
    for (scene, particles, bodies) in [
        ("assets/validation/dam_break.ron", 2000, 0),
        // 4800 lattice points less the 32 the fixed post stands on (no particle starts
        // inside a body).
        ("assets/validation/crate.ron", 4768, 3),
        ("assets/validation/drop.ron", 3341, 0),
    ] {
        let dir = out_dir(Path::new(scene).file_stem().unwrap().to_str().unwrap());
        let out = tidepool(&[
            "run",
            scene,
            "--seconds",
            "0.25",
            "--every",
            "0.1",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{scene}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json = String::from_utf8(out.stdout).unwrap();
        assert_eq!(json.lines().count(), 1, "one JSON line: {json}");
        assert_eq!(field(&json, "particles"), particles as f64, "{scene}");
        assert!(
            (field(&json, "sim_seconds") - 0.25).abs() <= 0.0006,
            "{json}"
        );
        assert_eq!(field(&json, "steps"), 250.0, "{json}");
        assert_eq!(field(&json, "particles_outside"), 0.0, "{json}");
        assert_eq!(field(&json, "nan_count"), 0.0, "{json}");
        assert!(field(&json, "particle_steps_per_second") > 0.0);
        assert!(field(&json, "density_error_mean_pct") < 15.0, "{json}");
        assert!(field(&json, "density_error_max_pct") >= field(&json, "density_error_mean_pct"));

        // Frames at t = 0, 0.1, 0.2 and the end (0.25).
        let (h, frames) = read_csv(&dir.join("frames.csv"));
        assert_eq!(h, "k,t");
        let times: Vec<f64> = frames.iter().map(|r| r[1].parse().unwrap()).collect();
        assert_eq!(times.len(), 4, "{scene}: frames at {times:?}");
        for (t, want) in times.iter().zip([0.0, 0.1, 0.2, 0.25]) {
            assert!(
                (t - want).abs() < 0.01,
                "{scene}: frame at {t}, expected {want}"
            );
        }
        assert_eq!(field(&json, "frames"), 4.0);
        for k in 0..4 {
            let (h, rows) = read_csv(&dir.join(format!("particles_{k:05}.csv")));
            assert_eq!(h, "x,y,z,vx,vy,vz,density,pressure,surface");
            assert_eq!(
                rows.len(),
                particles,
                "{scene} frame {k}: one row per particle"
            );
            for r in &rows {
                assert_eq!(r.len(), 9);
                let y: f32 = r[1].parse().unwrap();
                let rho: f32 = r[6].parse().unwrap();
                assert!(y.is_finite() && rho > 0.0, "{scene} frame {k}: row {r:?}");
                assert!(r[8] == "0" || r[8] == "1");
            }
            let (h, rows) = read_csv(&dir.join(format!("bodies_{k:05}.csv")));
            assert_eq!(h, "name,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz");
            assert_eq!(rows.len(), bodies, "{scene} frame {k}: one row per body");
            for r in &rows {
                assert_eq!(r.len(), 14);
                let q: Vec<f32> = r[4..8].iter().map(|v| v.parse().unwrap()).collect();
                let norm = q.iter().map(|v| v * v).sum::<f32>().sqrt();
                assert!((norm - 1.0).abs() < 1e-4, "unit quaternion: {r:?}");
            }
        }
        if bodies > 0 {
            // The dropped crate fell under gravity during the run (rapier steps with us).
            let y0: f32 = read_csv(&dir.join("bodies_00000.csv")).1[0][2]
                .parse()
                .unwrap();
            let y3: f32 = read_csv(&dir.join("bodies_00003.csv")).1[0][2]
                .parse()
                .unwrap();
            assert!(y0 - y3 > 0.1, "crate fell from {y0} to {y3}");
        }
    }
}

#[test]
fn set_overrides_reach_the_run() {
    let out = tidepool(&[
        "run",
        "assets/validation/dam_break.ron",
        "--seconds",
        "0.05",
        "--set",
        "solver.dt=0.0005",
        "--set",
        "fluids[0].blocks[0].max=(0.2, 0.2, 0.2)",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = String::from_utf8(out.stdout).unwrap();
    assert_eq!(field(&json, "steps"), 100.0, "dt 0.5 ms over 0.05 s");
    assert_eq!(field(&json, "particles"), 1000.0, "half the column");
}

#[test]
fn check_accepts_the_shipped_scenes_and_refuses_malformed_ones_by_line() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shipped = ["assets/scenes", "assets/validation"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap());
    for s in shipped {
        let p = s.unwrap().path();
        let out = tidepool(&["check", p.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{}: {}",
            p.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(String::from_utf8_lossy(&out.stdout).starts_with("ok: "));
    }
    for (file, line) in [
        ("tests/scenes/bad/03_negative_spacing.ron", 4),
        ("tests/scenes/bad/04_block_outside.ron", 5),
        ("tests/scenes/bad/21_duplicate_body_names.ron", 6),
    ] {
        let out = tidepool(&["check", file]);
        assert_eq!(out.status.code(), Some(1), "{file}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with(&format!("error: {file}:{line}:")),
            "{file}: expected line {line}, got {err}"
        );
    }
}

#[test]
fn every_subcommand_has_help_and_errors_are_one_line() {
    for cmd in ["run", "check", "bench", "play", "shot", "completions"] {
        let out = tidepool(&[cmd, "--help"]);
        assert!(out.status.success(), "{cmd} --help");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.starts_with(&format!("tidepool {cmd}")),
            "{cmd}: {text}"
        );
    }
    for args in [
        &["run", "assets/validation/dam_break.ron", "--seconds", "abc"][..],
        &["run", "assets/validation/dam_break.ron", "--seconds", "-1"],
        &["run", "assets/validation/dam_break.ron"],
        &["run", "assets/validation/nope.ron", "--seconds", "1"],
        &[
            "run",
            "tests/scenes/bad/06_absurd_count.ron",
            "--seconds",
            "1",
        ],
        &[
            "run",
            "assets/validation/dam_break.ron",
            "--seconds",
            "1",
            "--set",
            "fluids[0].spacing=-1",
        ],
        &[
            "run",
            "assets/validation/dam_break.ron",
            "--seconds",
            "1",
            "--every",
            "0",
        ],
        &["run", "assets/validation/dam_break.ron", "--bogus"],
        &[
            "check",
            "tests/scenes/bad/07_syntax_missing_paren.ron",
            "--bogus",
        ],
        &["bench", "--ordering", "spiral"],
        &["bench", "--particles", "0"],
        &["bench", "colliders", "--settle", "100"],
        &["bench", "colliders", "--rounds", "0"],
        &["bench", "colliders", "--only", "a teapot"],
        &["play", "assets/validation/dam_break.ron"],
        &["frobnicate"],
    ] {
        let out = tidepool(args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ") && err.lines().count() == 1,
            "{args:?}: {err}"
        );
    }
}

#[test]
fn run_with_surface_writes_a_closed_obj_and_a_ply_of_every_particle() {
    let dir = out_dir("surface");
    let out = tidepool(&[
        "run",
        "assets/validation/drop.ron",
        "--seconds",
        "0.1",
        "--every",
        "0.1",
        "--surface",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let particles = field(&String::from_utf8(out.stdout).unwrap(), "particles") as usize;
    for k in 0..2 {
        let obj = std::fs::read_to_string(dir.join(format!("surface_{k:05}.obj"))).unwrap();
        let v = obj.lines().filter(|l| l.starts_with("v ")).count();
        let vn = obj.lines().filter(|l| l.starts_with("vn ")).count();
        let faces: Vec<[usize; 3]> = obj
            .lines()
            .filter_map(|l| l.strip_prefix("f "))
            .map(|f| {
                let idx: Vec<usize> = f
                    .split_whitespace()
                    .map(|t| t.split("//").next().unwrap().parse().unwrap())
                    .collect();
                [idx[0], idx[1], idx[2]]
            })
            .collect();
        assert!(faces.len() > 100, "frame {k}: {} triangles", faces.len());
        assert_eq!(v, vn, "frame {k}: a normal per vertex");
        assert!(
            faces.iter().flatten().all(|&i| (1..=v).contains(&i)),
            "frame {k}: a face refers to a missing vertex"
        );
        // Closed: every edge in two faces, once each way.
        let mut edges = std::collections::HashMap::new();
        for f in &faces {
            for e in 0..3 {
                *edges.entry((f[e], f[(e + 1) % 3])).or_insert(0) += 1;
            }
        }
        let open = edges
            .keys()
            .filter(|(a, b)| edges.get(&(*b, *a)) != Some(&1) || edges[&(*a, *b)] != 1)
            .count();
        assert_eq!(open, 0, "frame {k}: {open} open edges in the OBJ");
        let ply = std::fs::read_to_string(dir.join(format!("particles_{k:05}.ply"))).unwrap();
        assert!(ply.starts_with("ply\nformat ascii 1.0\n"));
        assert!(ply.contains(&format!("element vertex {particles}\n")));
        let body = ply.split("end_header\n").nth(1).unwrap();
        assert_eq!(body.lines().count(), particles, "frame {k}: PLY rows");
        assert!(body.lines().all(|l| l.split_whitespace().count() == 6));
    }
}

/// Reads `"key":"text"` from a flat JSON object.
fn text_field<'a>(json: &'a str, key: &str) -> &'a str {
    let pat = format!("\"{key}\":\"");
    let start = json
        .find(&pat)
        .unwrap_or_else(|| panic!("no `{key}` in {json}"))
        + pat.len();
    let end = json[start..].find('"').unwrap();
    &json[start..start + end]
}

#[test]
fn run_reports_the_solver_its_steps_and_iterations() {
    let out = tidepool(&[
        "run",
        "assets/validation/dam_break.ron",
        "--seconds",
        "0.5",
        "--set",
        "solver.method=Dfsph",
        "--set",
        "solver.cfl=0.4",
        "--set",
        "solver.dt=0.005",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text_field(&json, "solver"), "Dfsph", "{json}");
    let (lo, mean, hi) = (
        field(&json, "dt_min"),
        field(&json, "dt_mean"),
        field(&json, "dt_max"),
    );
    assert!(
        lo > 0.0 && lo <= mean && mean <= hi && hi <= 0.005 + 1e-6,
        "dt {lo} ≤ {mean} ≤ {hi} ≤ 0.005: {json}"
    );
    // DFSPH takes steps several times Müller's 1 ms; each costs a few solver iterations.
    assert!(mean > 0.002, "mean dt {mean} s: {json}");
    assert!(
        (field(&json, "steps") - 0.5 / mean).abs() < 2.0,
        "steps × dt_mean = sim time: {json}"
    );
    let it = field(&json, "iterations_mean");
    assert!(
        (1.0..100.0).contains(&it),
        "iterations per step {it}: {json}"
    );
    // The mean |ρ − ρ0| of a splashing dam break is the free surface's deficit (DFSPH
    // corrects compression only); the resting tank of `solvers` tests the bulk.
    assert!(field(&json, "density_error_mean_pct") < 15.0, "{json}");
    // The compression alone is what the solve bounds (its default tolerance 0.1 %, held at
    // the predicted positions of each step): well under the mean error, which counts the
    // surface's deficit too.
    let compression = field(&json, "compression_mean_pct");
    assert!(
        (0.0..1.0).contains(&compression)
            && compression < 0.5 * field(&json, "density_error_mean_pct"),
        "compression {compression} %: {json}"
    );
    assert!(
        json.contains("\"warnings\":[]"),
        "a healthy run has no warning: {json}"
    );
    assert!(
        json.contains("\"pressure\":"),
        "stage_ms has the pressure stage: {json}"
    );
}

#[test]
fn a_run_that_blows_up_says_so() {
    // Müller's method at ten times its stable step.
    let out = tidepool(&[
        "run",
        "assets/validation/dam_break.ron",
        "--seconds",
        "0.5",
        "--set",
        "solver.dt=0.01",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("warning: ") && stderr.contains("unstable"),
        "stderr names the blow-up: {stderr}"
    );
    assert!(
        json.contains("\"warnings\":[\"") && json.contains("unstable"),
        "the summary carries it: {json}"
    );
    assert_eq!(text_field(&json, "solver"), "Muller2003");
    assert_eq!(field(&json, "dt_min"), 0.01, "{json}");
}

#[test]
fn version_and_completions_come_from_the_same_definitions() {
    let out = tidepool(&["--version"]);
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("tidepool {}", env!("CARGO_PKG_VERSION"))
    );
    let out = tidepool(&["completions", "bash"]);
    assert!(out.status.success());
    let script = String::from_utf8_lossy(&out.stdout);
    for word in [
        "tidepool",
        "run",
        "check",
        "bench",
        "--seconds",
        "--set",
        "trade",
    ] {
        assert!(script.contains(word), "the bash completion knows `{word}`");
    }
    // A missing required flag names it, on one line, and points at the subcommand's help.
    let out = tidepool(&["run", "assets/validation/dam_break.ron"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        err.contains("--seconds")
            && err.contains("tidepool run --help")
            && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn particles_lays_the_scene_at_a_budget_and_the_summary_says_so() {
    let pool = "assets/scenes/pool.ron";
    for n in [2_500u64, 12_000] {
        let arg = n.to_string();
        let out = tidepool(&["run", pool, "--seconds", "0.02", "--particles", &arg]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json = String::from_utf8(out.stdout).unwrap();
        let got = field(&json, "particles");
        assert!(
            (got / n as f64 - 1.0).abs() < 0.1,
            "--particles {n}: {got} particles ({json})"
        );
        assert_eq!(text_field(&json, "budget"), "count", "{json}");
        assert_eq!(field(&json, "particle_budget"), n as f64, "{json}");
        // The lattice's spacing for n particles in the pool's 0.6 × 0.28 × 0.39 m of water.
        let want = (0.6 * 0.28 * 0.39 / n as f64).cbrt();
        let spacing = field(&json, "spacing");
        assert!(
            (spacing / want - 1.0).abs() < 0.05,
            "spacing {spacing} m for {n} particles, expected about {want:.4} m"
        );
    }
    // The scene's own spacing: no budget.
    let out = tidepool(&["run", pool, "--seconds", "0.02"]);
    let json = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text_field(&json, "budget"), "scene", "{json}");
    assert!(json.contains("\"particle_budget\":null"), "{json}");
    assert!((field(&json, "spacing") - 0.02).abs() < 1e-6, "{json}");
    // Too few for the smallest body: the pool's capsule (8 cm across) holds the spacing at
    // 3.2 cm, and the run says so.
    let out = tidepool(&["run", pool, "--seconds", "0.02", "--particles", "100"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        (field(&json, "spacing") - 0.032).abs() < 1e-4,
        "the capsule's limit: {json}"
    );
    assert!(stderr.contains("capsule"), "the limit is named: {stderr}");
    // A bad value is refused with what was expected.
    let out = tidepool(&["run", pool, "--seconds", "0.02", "--particles", "lots"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("`auto` or `scene`"), "{stderr}");
}

#[test]
fn particles_auto_times_the_machine_and_picks_a_count_within_the_scene_limits() {
    let out = tidepool(&[
        "run",
        "assets/scenes/dam_break.ron",
        "--seconds",
        "0.02",
        "--particles",
        "auto",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let json = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text_field(&json, "budget"), "auto", "{json}");
    let asked = field(&json, "particle_budget");
    let got = field(&json, "particles");
    assert!(
        (got / asked - 1.0).abs() < 0.1,
        "auto asked {asked} and laid {got}"
    );
    // The calibration's probes start at the scene's count and move by at most 8x, then 2x.
    assert!(
        (500.0..=1_000_000.0).contains(&asked),
        "auto picked {asked} particles: {stderr}"
    );
    assert!(
        stderr.contains("ran at") && stderr.contains("real time"),
        "the calibration says what it measured: {stderr}"
    );
}
