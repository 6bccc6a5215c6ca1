//! Scene files: the shipped scenes load and describe what they say; every malformed file in
//! tests/scenes/bad is refused with the line, column, field and message its first line
//! expects (`// expect: LINE:COL FIELD | MESSAGE PART`); `--set` overrides.

use std::path::{Path, PathBuf};
use tidepool::scene::{self, Origin, Scene};

/// The validation and benchmark scenes (the play scenes are in assets/scenes, run by
/// `plugin::every_play_scene_runs_a_simulated_second_healthy`).
fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/validation")
}

fn load(name: &str, overrides: &[&str]) -> Result<Scene, scene::SceneErrors> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    scene::load_file(&scenes_dir().join(name), &o)
}

#[test]
fn shipped_scenes_load_with_the_particle_counts_they_describe() {
    let expect = [
        ("resting_tank.ron", 8000),
        ("dam_break.ron", 2000),
        ("drop.ron", 25 * 5 * 25 + 6 * 6 * 6),
        ("tap.ron", 0),
        ("two_fluids.ron", 20 * 5 * 10 + 10 * 15 * 10),
        ("crate.ron", 30 * 8 * 20),
        // Lattice points; the spawn leaves out those inside bodies.
        ("densities.ron", 45 * 15 * 20),
        ("heavy_ball.ron", 50 * 12 * 20),
        ("glass.ron", 13 * 12 * 13),
    ];
    for (name, n) in expect {
        let s = load(name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        let built = scene::build(&s).unwrap();
        let total: usize = built.fluids.iter().map(|(_, f)| f.len()).sum();
        assert_eq!(total, n, "{name}: particle count");
    }
    let mut files: Vec<_> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(
        files.len(),
        expect.len(),
        "every shipped scene is checked here"
    );
}

#[test]
fn malformed_scenes_are_refused_with_line_column_and_field() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/bad");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 20, "only {} malformed files", files.len());
    let mut wrong = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("// expect: "))
            .unwrap_or_else(|| panic!("{}: no `// expect:` line", f.display()));
        let (place, part) = expect.split_once(" | ").unwrap();
        let (pos, field) = place.split_once(' ').unwrap_or((place, ""));
        let (line, col) = pos.split_once(':').unwrap();
        let (line, col): (usize, usize) = (line.parse().unwrap(), col.parse().unwrap());
        let errors = match scene::load_file(f, &[]) {
            Ok(_) => {
                wrong.push(format!("{}: accepted", f.display()));
                continue;
            }
            Err(e) => e,
        };
        let e = errors.first();
        let ok = e.origin == Origin::File { line, column: col }
            && e.field == field
            && e.message.contains(part)
            && e.to_string()
                .starts_with(&format!("{}:{line}:{col}: ", f.display()));
        if !ok {
            wrong.push(format!("{}: expected {expect}, got {e}", f.display()));
        }
    }
    assert!(wrong.is_empty(), "\n{}", wrong.join("\n"));
}

#[test]
fn overrides_change_fields_and_are_checked_like_the_file() {
    let s = load(
        "dam_break.ron",
        &["solver.dt=0.0005", "fluids[0].spacing=0.01"],
    )
    .unwrap();
    let built = scene::build(&s).unwrap();
    let f = &built.fluids[0].1;
    assert_eq!(f.params().dt, 0.0005);
    assert_eq!(f.params().spacing, 0.01);
    assert_eq!(
        f.len(),
        8 * 2000,
        "half the spacing, eight times the particles"
    );
    // A field the file does not write is inserted.
    let s = load("dam_break.ron", &["solver.models.surface_tension=false"]).unwrap();
    assert!(!s.solver.models.surface_tension);
    let s = load("crate.ron", &["bodies[1].shape.radius=0.05"]).unwrap();
    assert_eq!(s.bodies[1].shape, scene::ShapeSpec::Ball { radius: 0.05 });

    let cases = [
        (
            "fluids[0].spacing=-1",
            "fluids[0].spacing",
            "a finite number > 0",
        ),
        ("solver.dt=fast", "solver.dt", ""),
        (
            "fluids[4].spacing=0.01",
            "fluids[4].spacing",
            "fluids has 1 entries",
        ),
        (
            "solver.colour=1",
            "solver.colour",
            "unexpected field named `colour`",
        ),
        ("solver.dt", "", "expected PATH=VALUE"),
        ("fluids[x]=1", "", "not a field path"),
    ];
    for (o, field, part) in cases {
        let e = load("dam_break.ron", &[o]).expect_err(o);
        let e = e.first();
        assert_eq!(e.origin, Origin::Override(o.to_string()), "{o}: {e}");
        assert!(
            e.field.starts_with(field) && e.message.contains(part),
            "{o}: expected field {field} and `{part}`, got {e}"
        );
    }
}
