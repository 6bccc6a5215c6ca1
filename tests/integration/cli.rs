//! The `tidepool` binary: headless runs print a parseable JSON summary with physical numbers.

use std::process::Command;

fn tidepool(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tidepool"))
        .args(args)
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

#[test]
fn run_prints_a_physical_summary() {
    let out = tidepool(&[
        "run",
        "--scenario",
        "dam-break",
        "--particles",
        "1500",
        "--seconds",
        "0.2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = String::from_utf8(out.stdout).unwrap();
    assert_eq!(field(&json, "steps"), 200.0);
    assert!((field(&json, "sim_seconds") - 0.2).abs() < 1e-3);
    assert_eq!(field(&json, "particles_outside"), 0.0);
    assert_eq!(field(&json, "nan_count"), 0.0);
    assert!(field(&json, "particles") >= 1400.0);
    // A collapsing column 0.2 s in: moving, but far from exploding.
    let v = field(&json, "max_speed");
    assert!(v > 0.5 && v < 5.0, "max speed {v} m/s");
    assert!(field(&json, "density_error_mean_pct") < 10.0);
}

#[test]
fn bad_arguments_fail_with_a_reason() {
    for args in [
        &["run", "--seconds", "abc"][..],
        &["run", "--seconds", "-1"],
        &["run", "--scenario", "nope"],
        &["run", "--bogus"],
        &["run", "--particles", "0"],
        &["run", "--particles", "100000000"],
        &["bench", "--ordering", "spiral"],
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
