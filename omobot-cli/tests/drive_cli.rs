//! `omobot fit-motors` and `omobot trajectory` on the robot's real logs: the fit equals
//! `scipy.optimize.curve_fit` to 1e-4 relative, broken logs are clear errors, and the circle
//! experiment is deterministic and favours system identification.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn omobot() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omobot"))
}

#[path = "../../tests/common/mod.rs"]
mod common;

use common::in_ci;

fn data_dir() -> Option<PathBuf> {
    let dir = common::data_dir();
    common::require(dir.is_some(), "the shared data folder (OMOBOT_DATA or ../shared/data)").then_some(dir).flatten()
}

fn motor_log() -> Option<PathBuf> {
    data_dir().map(|d| d.join("omobot_js/extra/pwmX_vs_W.csv"))
}

fn fit_json(log: &Path, form: &str) -> serde_json::Value {
    let out = omobot().args(["fit-motors", "--json", "--model", form]).arg(log).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn fit_equals_scipy_curve_fit() {
    let Some(log) = motor_log() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_motor_fit.py");
    let py = Command::new("python3").arg(&script).arg(&log).output();
    let py = match py {
        Ok(o) if o.status.success() => o,
        other => {
            assert!(!in_ci(), "python3 with numpy and scipy is required under CI: {other:?}");
            eprintln!("note: skipping, python3 with scipy is not available");
            return;
        }
    };
    let scipy: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
    for form in ["paper", "speed"] {
        let ours = fit_json(&log, form);
        for w in 0..4 {
            let m = &ours["models"]["wheels"][w];
            let got = [
                &m["positive"]["b"],
                &m["positive"]["c"],
                &m["negative"]["b"],
                &m["negative"]["c"],
                &m["positive"]["b_std_err"],
                &m["positive"]["c_std_err"],
                &m["negative"]["b_std_err"],
                &m["negative"]["c_std_err"],
            ];
            for (k, g) in got.iter().enumerate() {
                let g = g.as_f64().unwrap();
                let want = scipy[form][w][k].as_f64().unwrap();
                assert!((g - want).abs() <= 1e-4 * want.abs(), "{form} wheel {w} value {k}: ours {g}, scipy {want}");
            }
        }
    }
}

#[test]
fn fit_motors_prints_table_and_plot() {
    let Some(log) = motor_log() else { return };
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("fit.png");
    let out = omobot().arg("fit-motors").arg(&log).arg("--plot").arg(&png).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("positive  b") && text.contains("negative  b") && text.contains("FL") && text.contains("RR"));
    assert_eq!(image::open(&png).unwrap().width(), 1200);
}

#[test]
fn broken_logs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &str); 5] = [
        ("nan.csv", "100,1,2,3,4\n110,1,nan,3,4\n", "nan.csv:2"),
        ("text.csv", "100,1,2,3,4\n110,1,fast,3,4\n", "text.csv:2"),
        ("ragged.csv", "100,1,2,3,4\n110,1,2\n", "ragged.csv:2"),
        ("zero.csv", "0,0,0,0,0\n", "zero.csv"),
        ("onedir.csv", "100,1,1,1,1\n150,2,2,2,2\n200,3,3,3,3\n250,3.5,3.5,3.5,3.5\n", "Negative"),
    ];
    for (name, content, expect) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, content).unwrap();
        let out = omobot().arg("fit-motors").arg(&p).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expect), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    // The real degenerate log of the robot.
    if let Some(d) = data_dir() {
        let out = omobot().arg("fit-motors").arg(d.join("omobot_js/extra/pwmX_vs_W_2.csv")).output().unwrap();
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).contains("pwmX_vs_W_2.csv"));
    }
}

#[test]
fn circle_experiment_is_deterministic_and_sysid_wins() {
    let Some(log) = motor_log() else { return };
    let run = || {
        let out =
            omobot().args(["trajectory", "--json", "--circle-radius-m", "0.65", "--seed", "3"]).arg("--log").arg(&log).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let a = run();
    assert_eq!(a, run());
    let rms = |i: usize| a["runs"][i]["rms_deviation_m"].as_f64().unwrap();
    assert_eq!(a["runs"][0]["controller"], "sysid");
    assert!(rms(0) < rms(1) / 3.0, "sysid {} vs linear {}", rms(0), rms(1));
}
