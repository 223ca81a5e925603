//! Runs the library examples (`examples/`) as a user would, from the checkout root, and checks
//! what they print: `cargo test` builds them, this test runs them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::PathBuf;
use std::process::Command;

/// `target/<profile>/examples/<name>`, beside this test's `target/<profile>/deps/`.
fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(|d| d.parent()).unwrap();
    profile_dir.join("examples").join(name)
}

fn run(name: &str, args: &[&str]) -> String {
    let bin = example(name);
    assert!(bin.is_file(), "{} was not built (cargo test builds the examples)", bin.display());
    let out = Command::new(&bin).args(args).current_dir(common::root()).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{name} failed: {}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    stdout
}

#[test]
fn human_view_warp_writes_one_png_per_view() {
    let dir = tempfile::tempdir().unwrap();
    let out = run("human_view_warp", &["assets/images/bus.jpg", dir.path().to_str().unwrap()]);
    assert_eq!(out.lines().count(), 5, "{out}");
    let pngs =
        std::fs::read_dir(dir.path()).unwrap().filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png")).count();
    assert_eq!(pngs, 5);
}

#[test]
fn classify_rules_mlp_judges_every_reference_person() {
    let out = run("classify_rules_mlp", &[]);
    // bus.jpg has 4 reference persons and zidane.jpg 2.
    assert_eq!(out.lines().count(), 6, "{out}");
    assert!(out.lines().all(|l| l.contains("rules ") && l.contains("MLP ")), "{out}");
}

#[test]
fn detect_one_runs_the_fall_detector() {
    if !common::require(omobot::vision::find_onnxruntime().is_ok(), "an ONNX Runtime library (pip install onnxruntime)") {
        return;
    }
    let out = run("detect_one", &["assets/images/bus.jpg"]);
    // bus.jpg seen from the sampled human-height views: people found, none fallen, a view chosen.
    let persons: Vec<&str> = out.lines().filter(|l| l.starts_with("score ")).collect();
    assert!(!persons.is_empty() && persons.iter().all(|l| l.ends_with("NotFallen") || l.ends_with("NotJudged")), "{out}");
    assert!(out.lines().any(|l| l.starts_with("chosen view: plane at ")), "{out}");
}

#[test]
fn mecanum_kinematics_round_trips() {
    let out = run("mecanum_kinematics", &[]);
    assert!(out.contains("round trip exact to"), "{out}");
}

#[test]
fn fit_motors_csv_recovers_known_hyperbolas() {
    let out = run("fit_motors_csv", &[]);
    assert!(out.contains("recovered the known hyperbolas"), "{out}");
}

#[test]
fn simulated_patrol_ends_a_round_without_collisions() {
    let out = run("simulated_patrol", &[]);
    let last = out.lines().last().unwrap_or_default();
    assert!(last.starts_with("outcome: ") && last.ends_with(" 0 collision(s)"), "{out}");
    if omobot::vision::find_onnxruntime().is_ok() {
        // The real detector sees the upright resident of the built-in home.
        assert!(last.starts_with("outcome: person_ok"), "{out}");
    }
}
