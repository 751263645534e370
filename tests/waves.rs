//! `flotilla waves` end to end: the JSON of a shipped blueprint, the SVG, and rejected numbers.

mod support;

use std::process::Command;

use serde_json::Value;
use support::number;

fn blueprint(name: &str) -> String {
    let path = support::deploy_dir().join("blueprints").join(name);
    path.to_str()
        .expect("the checkout's path is UTF-8")
        .to_string()
}

fn waves(args: &[&str]) -> (bool, String, String) {
    let run = Command::new(support::FLOTILLA)
        .arg("waves")
        .args(args)
        .output()
        .expect("flotilla waves runs");
    (
        run.status.success(),
        String::from_utf8_lossy(&run.stdout).into_owned(),
        String::from_utf8_lossy(&run.stderr).into_owned(),
    )
}

#[test]
fn waves_json_gives_raos_per_module_and_loads_per_connection_of_the_island() {
    let island = blueprint("island6.txt");
    let (ok, stdout, stderr) = waves(&[&island, "--json"]);
    assert!(ok, "stderr: {stderr}");
    let summary: Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    // The default wave is the paper's 88 m sea at pool scale: 7.3 m long, 2.17 s.
    let period = number(&summary, "period_s");
    assert!((period - 2.17).abs() < 0.01, "{period}");
    let modules = summary["modules"].as_array().expect("modules");
    assert_eq!(modules.len(), 6);
    for module in modules {
        // The island is 1.4 m across: it rides the 7.3 m wave.
        let heave = number(module, "heave_rao");
        assert!((0.8..1.2).contains(&heave), "{module}");
        let k = 2.0 * std::f64::consts::PI / number(&summary, "wavelength_m");
        let pitch = number(module, "pitch_rao");
        assert!(
            (0.5 * k..1.5 * k).contains(&pitch),
            "head seas pitch the modules: {module}"
        );
        assert!(number(module, "roll_rao") < 0.1 * k, "{module}");
    }
    let connections = summary["connections"].as_array().expect("connections");
    assert_eq!(connections.len(), 6);
    for connection in connections {
        for key in ["moment_nm", "shear_n", "relative_m"] {
            let value = number(connection, key);
            assert!(value.is_finite() && value >= 0.0, "{key}: {connection}");
        }
        // Tens of newtons at most at pool scale (the paper's 300 kN is 174 N here).
        assert!(number(connection, "shear_n") < 174.0, "{connection}");
        assert!(number(connection, "relative_m") < 0.05, "{connection}");
    }
    assert!(connections.iter().any(|c| number(c, "shear_n") > 0.0));
}

#[test]
fn waves_on_the_bridge_at_full_scale_loads_the_ramps_joints_and_draws_an_svg() {
    let bridge = blueprint("bridge33.txt");
    let svg = std::env::temp_dir()
        .join(support::unique("waves-"))
        .with_extension("svg");
    let svg_path = svg.to_str().expect("temp path is UTF-8");
    let (ok, stdout, stderr) = waves(&[
        &bridge,
        "--scale",
        "full",
        "--stiffness",
        "rigid",
        "--period",
        "7.5",
        "--height",
        "1.25",
        "--heading",
        "90",
        "--json",
        "--svg",
        svg_path,
    ]);
    assert!(ok, "stderr: {stderr}");
    let summary: Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!(summary["modules"].as_array().map(Vec::len), Some(33));
    let connections = summary["connections"].as_array().expect("connections");
    let to_ramps = connections
        .iter()
        .filter(|c| !c["north_fixed"].is_null() || !c["south_fixed"].is_null())
        .count();
    assert!(to_ramps >= 4, "joints to both ramps: {to_ramps}");
    let moment = number(&summary, "max_moment_nm");
    assert!(moment > 1e3 && moment < 1e8, "full-scale moment {moment}");
    let picture = std::fs::read_to_string(&svg).expect("the SVG was written");
    let _ = std::fs::remove_file(&svg);
    assert!(picture.starts_with("<svg") && picture.trim_end().ends_with("</svg>"));
    assert_eq!(
        picture.matches("<polyline").count(),
        3,
        "heave, roll and pitch RAOs"
    );
    assert_eq!(picture.matches("<title>").count(), connections.len());
}

#[test]
fn waves_rejects_numbers_out_of_range_naming_the_range() {
    let island = blueprint("island6.txt");
    for (flag, value, range) in [
        ("--period", "-1", "(0, 1000]"),
        ("--height", "nan", "(0, 100]"),
        ("--heading", "720", "[-360, 360]"),
        ("--stiffness", "tension:2", "[0, 1]"),
        ("--stiffness", "soft", "tension:F"),
    ] {
        let (ok, _, stderr) = waves(&[&island, flag, value]);
        assert!(!ok, "{flag} {value} is rejected");
        assert!(stderr.contains(range), "{flag} {value}: {stderr}");
    }
}

#[test]
fn waves_without_docking_geometry_hold_vertical_slip_more_weakly() {
    let island = blueprint("island6.txt");
    let run = |extra: &[&str]| -> Value {
        let mut args = vec![
            island.as_str(),
            "--json",
            "--stiffness",
            "tension:0.2",
            "--period",
            "0.8",
        ];
        args.extend_from_slice(extra);
        let (ok, stdout, stderr) = waves(&args);
        assert!(ok, "stderr: {stderr}");
        serde_json::from_str(stdout.trim()).expect("one JSON object")
    };
    let fitted = run(&[]);
    let bare = run(&["--no-docking-geometry"]);
    assert_eq!(bare["stiffness"]["docking_geometry"], false);
    let shear = |v: &Value| number(&v["stiffness"], "shear_n_per_m_brick_joint");
    assert!(shear(&bare) < 0.1 * shear(&fitted));
    assert!(number(&bare, "max_relative_m") > number(&fitted, "max_relative_m"));
}
