//! `omobot fit-motors`: per-wheel motor models from a PWM/speed log, laid out like the paper's Table II.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_drive::{HyperbolaFit, ModelForm, MotorLog, WHEEL_NAMES, WheelMotorModels};
use plotters::prelude::*;

use crate::plot::{init_fonts, plot_err, write_png};

#[derive(Args)]
pub struct FitMotorsArgs {
    /// Log file(s): CSV, no header, PWM then wheel speeds 1–4 (or speed,PWM pairs per wheel).
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// Model form.
    #[arg(long, value_enum, default_value = "paper")]
    model: ModelForm,
    /// Print the fit as JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Write a PNG of data and fit; with several logs, one PNG per log named PLOT's stem + `-` +
    /// the log's stem (never one over another).
    #[arg(long)]
    plot: Option<PathBuf>,
}

fn table(log: &MotorLog, m: &WheelMotorModels) -> String {
    let form = match m.form {
        ModelForm::Paper => "u = b/ω + c (u: PWM, ω: rad/s; residuals in PWM)",
        ModelForm::Speed => "ω = b + c/u (u: PWM, ω: rad/s; residuals in rad/s)",
    };
    let mut s = format!("{}: {} samples, model {form}\n", log.source.display(), log.samples.len());
    s += &format!("{:<22}{:>18}{:>18}{:>18}{:>18}\n", "", WHEEL_NAMES[0], WHEEL_NAMES[1], WHEEL_NAMES[2], WHEEL_NAMES[3]);
    type Getter = fn(&HyperbolaFit) -> f64;
    let rows: [(&str, bool, Getter); 10] = [
        ("positive  b", true, |f| f.b),
        ("          c", true, |f| f.c),
        ("negative  b", false, |f| f.b),
        ("          c", false, |f| f.c),
        ("positive  se(b)", true, |f| f.b_std_err),
        ("          se(c)", true, |f| f.c_std_err),
        ("negative  se(b)", false, |f| f.b_std_err),
        ("          se(c)", false, |f| f.c_std_err),
        ("R² +/−", true, |f| f.r_squared),
        ("RMS residual +/−", true, |f| f.rms_residual),
    ];
    for (i, (name, pos, get)) in rows.iter().enumerate() {
        if i == 4 || i == 8 {
            s.push('\n');
        }
        s += &format!("{name:<22}");
        for w in &m.wheels {
            if i >= 8 {
                s += &format!("{:>18}", format!("{:.4}/{:.4}", get(&w.positive), get(&w.negative)));
            } else {
                s += &format!("{:>18.5}", get(if *pos { &w.positive } else { &w.negative }));
            }
        }
        s.push('\n');
    }
    let n: Vec<String> = m.wheels.iter().map(|w| format!("{}/{}", w.positive.n, w.negative.n)).collect();
    s += &format!("{:<22}{:>18}{:>18}{:>18}{:>18}\n", "samples used +/−", n[0], n[1], n[2], n[3]);
    s
}

fn plot(log: &MotorLog, m: &WheelMotorModels, path: &Path) -> anyhow::Result<()> {
    init_fonts();
    write_png(path, (1200, 900), |root| {
        root.fill(&WHITE).map_err(plot_err(path))?;
        let areas = root.split_evenly((2, 2));
        for (w, area) in areas.iter().enumerate() {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("wheel {} ({})", w + 1, WHEEL_NAMES[w]), ("sans-serif", 22))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(45)
                .build_cartesian_2d(-260f64..260f64, -4.5f64..4.5f64)
                .map_err(plot_err(path))?;
            chart.configure_mesh().x_desc("PWM").y_desc("speed (rad/s)").draw().map_err(plot_err(path))?;
            chart
                .draw_series(log.samples.iter().map(|s| Circle::new((s.pwm[w], s.speed_rad_s[w]), 3, BLUE.filled())))
                .map_err(plot_err(path))?
                .label("logged")
                .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
            let model = m.wheels[w];
            for sign in [1.0, -1.0] {
                let curve = (0..=205).map(|k| sign * (50.0 + f64::from(k))).map(|u| (u, model.speed_for_pwm(u)));
                let series = chart.draw_series(LineSeries::new(curve, RED.stroke_width(2))).map_err(plot_err(path))?;
                if sign > 0.0 {
                    series.label("fit").legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(2)));
                }
            }
            chart.configure_series_labels().border_style(BLACK).draw().map_err(plot_err(path))?;
        }
        root.present().map_err(plot_err(path))?;
        Ok(())
    })
}

/// One plot file per log: `plot` itself for one log; else `STEM-LOGSTEM.EXT` beside it, with
/// `-2`, `-3`, … added when two logs share a stem, so no plot overwrites another.
fn plot_paths(plot: &Path, logs: &[PathBuf]) -> Vec<PathBuf> {
    if logs.len() <= 1 {
        return vec![plot.to_path_buf(); logs.len()];
    }
    let stem = plot.file_stem().map_or_else(|| "fit".into(), |s| s.to_string_lossy().into_owned());
    let ext = plot.extension().map_or_else(|| "png".into(), |e| e.to_string_lossy().into_owned());
    let dir = plot.parent().unwrap_or(Path::new(""));
    let mut taken: Vec<PathBuf> = Vec::with_capacity(logs.len());
    for log in logs {
        let log_stem = log.file_stem().map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
        let mut candidate = dir.join(format!("{stem}-{log_stem}.{ext}"));
        let mut k = 2;
        while taken.contains(&candidate) {
            candidate = dir.join(format!("{stem}-{log_stem}-{k}.{ext}"));
            k += 1;
        }
        taken.push(candidate);
    }
    taken
}

pub fn run(args: FitMotorsArgs) -> anyhow::Result<ExitCode> {
    let mut failed = 0;
    let plots = args.plot.as_deref().map(|p| plot_paths(p, &args.logs));
    for (k, path) in args.logs.iter().enumerate() {
        let result = MotorLog::read(path).map_err(anyhow::Error::from).and_then(|log| {
            let m = WheelMotorModels::fit(&log, args.model)?;
            Ok((log, m))
        });
        match result {
            Ok((log, m)) => {
                if args.json {
                    println!("{}", serde_json::to_string(&serde_json::json!({"log": path.display().to_string(), "models": m}))?);
                } else {
                    println!("{}", table(&log, &m));
                }
                if let Some(p) = plots.as_ref().and_then(|p| p.get(k)) {
                    plot(&log, &m, p).with_context(|| format!("plot for {}", path.display()))?;
                    eprintln!("wrote {}", p.display());
                }
            }
            Err(e) => {
                failed += 1;
                eprintln!("error: {e:#}");
            }
        }
    }
    Ok(if failed > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn several_logs_get_one_plot_each() {
        // Regression (#13): `fit-motors --plot fit.png` with two logs wrote both plots to fit.png.
        let one = plot_paths(Path::new("out/fit.png"), &[PathBuf::from("a/pwm1_vs_W.csv")]);
        assert_eq!(one, [PathBuf::from("out/fit.png")]);
        let logs = [PathBuf::from("a/pwm1_vs_W.csv"), PathBuf::from("a/pwm2_vs_W.csv"), PathBuf::from("b/pwm1_vs_W.csv")];
        let paths = plot_paths(Path::new("out/fit.png"), &logs);
        assert_eq!(
            paths,
            ["out/fit-pwm1_vs_W.png", "out/fit-pwm2_vs_W.png", "out/fit-pwm1_vs_W-2.png"].map(PathBuf::from),
            "distinct even when two logs share a name"
        );
    }
}
