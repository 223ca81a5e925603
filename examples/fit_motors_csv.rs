//! Fits the per-wheel motor models (the paper's Table II) to a PWM/speed log and prints them.
//!
//! `cargo run --example fit_motors_csv [-- LOG.csv]`
//!
//! Without an argument it writes a small log of known hyperbolas into a temporary folder
//! (ω = ±bᵢ + cᵢ/u per wheel, `omobot.yaml`'s calibration), fits it and checks the fit recovers
//! them. With an argument it fits that log (CSV without a header: PWM then the four wheel speeds
//! in rad/s, or speed,PWM pairs per wheel), e.g. `../shared/data/omobot_js/extra/pwmX_vs_W.csv`.
#![allow(clippy::print_stdout)]

use std::path::{Path, PathBuf};

use omobot::drive::{ModelForm, MotorLog, WHEEL_NAMES, WheelMotorModels};

/// Writes a log of the published calibration's curves, every 5 PWM outside the dead band.
fn write_known_log(dir: &Path, truth: &WheelMotorModels) -> std::io::Result<PathBuf> {
    let mut text = String::new();
    for k in (10..=51).flat_map(|k| [k, -k]) {
        let u = f64::from(k * 5);
        let speeds = truth.wheels.map(|m| m.speed_for_pwm(u));
        text += &format!("{u},{},{},{},{}\n", speeds[0], speeds[1], speeds[2], speeds[3]);
    }
    std::fs::create_dir_all(dir)?;
    let path = dir.join("known_hyperbola.csv");
    std::fs::write(&path, text)?;
    Ok(path)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let truth = WheelMotorModels::omobot_published();
    let given = std::env::args().nth(1).map(PathBuf::from);
    let temp = std::env::temp_dir().join(format!("omobot-fit-motors-{}", std::process::id()));
    let path = match &given {
        Some(p) => p.clone(),
        None => write_known_log(&temp, &truth)?,
    };
    let log = MotorLog::read(&path);
    if given.is_none() {
        std::fs::remove_dir_all(&temp)?;
    }
    let log = log?;
    println!("{}: {} samples", path.display(), log.samples.len());
    let models = WheelMotorModels::fit(&log, ModelForm::Speed)?;
    println!("ω = b + c/u (u: PWM, ω: rad/s)");
    println!("{:<6}{:>12}{:>12}{:>12}{:>12}{:>10}", "wheel", "b+", "c+", "b−", "c−", "R² +");
    for (name, m) in WHEEL_NAMES.iter().zip(&models.wheels) {
        println!(
            "{name:<6}{:>12.5}{:>12.5}{:>12.5}{:>12.5}{:>10.6}",
            m.positive.b, m.positive.c, m.negative.b, m.negative.c, m.positive.r_squared
        );
    }
    if given.is_none() {
        // The log is exact, so the fit must give back the curves it was made from.
        for (fit, want) in models.wheels.iter().zip(&truth.wheels) {
            let err = [
                fit.positive.b - want.positive.b,
                fit.positive.c - want.positive.c,
                fit.negative.b - want.negative.b,
                fit.negative.c - want.negative.c,
            ]
            .iter()
            .fold(0.0f64, |m, e| m.max(e.abs()));
            if err > 1e-6 {
                return Err(format!("the fit missed the known hyperbola by {err:e}").into());
            }
        }
        println!("recovered the known hyperbolas");
    }
    Ok(())
}
