//! `omobot replay BAG`: a ROS 1 bag through the fall detector and the scan-matching localisation
//! (see [`omobot_ros::replay_bag`]); prints one JSON event per camera frame and a summary.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use omobot_drive::Pose2;

use crate::cli_args::ModelArgs;

#[derive(Args)]
pub struct ReplayArgs {
    /// The bag (ROS bag format 2.0, uncompressed chunks).
    bag: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    /// Only localise: do not run the fall detector.
    #[arg(long)]
    no_detect: bool,
    /// Pose T_map_base at the first odometry message (x y yaw, metres and radians).
    #[arg(long, num_args = 3, value_names = ["X", "Y", "YAW"], allow_negative_numbers = true, default_values_t = [0.0, 0.0, 0.0])]
    start: Vec<f64>,
}

pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    let mut detector = if args.no_detect { None } else { Some(args.model.detector()?) };
    let start = Pose2::new(args.start[0], args.start[1], args.start[2]);
    let summary = omobot_ros::replay_bag(&args.bag, start, detector.as_mut(), |event| match serde_json::to_string(event) {
        Ok(line) => println!("{line}"),
        Err(e) => eprintln!("event: {e}"),
    })?;
    println!(
        "{}",
        serde_json::json!({
            "summary": {
                "messages": summary.messages,
                "scans": summary.scans,
                "odometry": summary.odometry,
                "frames": summary.frames,
                "falls": summary.falls,
                "localised": summary.localised,
                "had_map": summary.had_map,
                "pose": [summary.pose.x_m, summary.pose.y_m, summary.pose.theta_rad],
            }
        })
    );
    Ok(ExitCode::SUCCESS)
}
