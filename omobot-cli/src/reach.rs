//! `omobot reach`: the robot's body model against the poses the real robot occupied while
//! mapping its room (`omobot_patrol::reach_report`): the fraction collision-free at their recorded
//! yaw and reachable by the planner from the dock, and the landmarks it can plan to, for the
//! footprint of the move_base parameters and for the 0.274 m disc.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use omobot_patrol::{PoseReach, reach_report};

use crate::data_path::data_file;

#[derive(Args)]
pub struct ReachArgs {
    /// The data folder holding `omobot_js/` (or that folder itself); default: `$OMOBOT_DATA`, else
    /// `shared/data` beside the current folder or the executable.
    #[arg(long)]
    data: Option<PathBuf>,
    /// Print the report as JSON instead of the table.
    #[arg(long)]
    json: bool,
}

fn omobot_js(data: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    match data {
        Some(d) if d.join("omobot_js").is_dir() => Ok(d.join("omobot_js")),
        Some(d) => Ok(d),
        None => data_file("omobot_js/landmarks.json")
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .context("no --data given and omobot_js/ not found under $OMOBOT_DATA or ../shared/data"),
    }
}

fn landmarks(r: &PoseReach) -> String {
    let reached: Vec<&str> = r.landmarks.iter().filter(|l| l.1).map(|l| l.0.as_str()).collect();
    let missed: Vec<&str> = r.landmarks.iter().filter(|l| !l.1).map(|l| l.0.as_str()).collect();
    if missed.is_empty() {
        format!("all {} ({})", reached.len(), reached.join(" "))
    } else {
        format!("{} (not {})", reached.join(" "), missed.join(" "))
    }
}

pub fn run(args: ReachArgs) -> anyhow::Result<ExitCode> {
    let dir = omobot_js(args.data)?;
    let report = reach_report(&dir).with_context(|| format!("checking the body models on {}", dir.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    let (f, d) = (&report.footprint, &report.disc);
    let vertices: Vec<String> = report.footprint_vertices.iter().map(|v| format!("[{:.3}, {:.3}]", v.0, v.1)).collect();
    println!(
        "footprint (move_base): {}; inscribed {:.3} m, circumscribed {:.3} m",
        vertices.join(" "),
        report.footprint_radii_m.0,
        report.footprint_radii_m.1
    );
    println!("disc (omobot.yaml): radius {:.3} m", report.disc_radius_m);
    println!("{} poses the robot occupied while mapping map_201 ({} with a yaw):", f.poses, f.with_yaw);
    println!("{:<34}{:>12}{:>12}", "", "footprint", "disc");
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    println!(
        "{:<34}{:>12}{:>12}",
        "collision-free at the recorded yaw",
        pct(f.collision_free_fraction()),
        pct(d.collision_free_fraction())
    );
    println!("{:<34}{:>12}{:>12}", "reachable from the dock", pct(f.reachable_fraction()), pct(d.reachable_fraction()));
    println!(
        "{:<34}{:>12}{:>12}",
        "  with the planner's goal snapping",
        pct(f.reachable_snapped_fraction()),
        pct(d.reachable_snapped_fraction())
    );
    println!("landmarks planned to from the dock: footprint {}; disc {}", landmarks(f), landmarks(d));
    Ok(ExitCode::SUCCESS)
}
