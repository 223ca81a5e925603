//! `omobot`: the command line of the omobot workspace.
#![allow(clippy::print_stdout, clippy::print_stderr)]

mod alert_cmd;
mod bench;
mod cli_args;
mod data_path;
mod detect;
#[cfg(feature = "opencv")]
mod dock_trials;
mod eval_falls;
mod fit_motors;
mod input_files;
mod low_view;
mod patrol;
mod plot;
mod progress;
mod reach;
#[cfg(feature = "ros1")]
mod replay;
mod robustness;
#[cfg(feature = "ros1")]
mod ros;
mod round_print;
mod sim_world;
mod soak;
mod train_mlp;
mod train_view_scorer;
mod trajectory;
mod watch;

use clap::{Parser, Subcommand};

/// Fall detection and drive tools for the Omobot low-cost home robot.
#[derive(Parser)]
#[command(name = "omobot", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Detect persons and judge falls in images.
    Detect(detect::DetectArgs),
    /// Measure the pipeline's stages against bare model inference.
    Bench(bench::BenchArgs),
    /// Fit per-wheel motor models to PWM/speed logs (the paper's Table II).
    FitMotors(fit_motors::FitMotorsArgs),
    /// The circle experiment: open-loop control with and without system identification.
    Trajectory(trajectory::TrajectoryArgs),
    /// Evaluate fall detection on a labelled dataset: every model × viewpoint × classifier.
    EvalFalls(eval_falls::EvalFallsArgs),
    /// Train the 34-20-20-2 fall MLP on a dataset's labelled boxes.
    TrainMlp(train_mlp::TrainMlpArgs),
    /// Fit the learned view criterion on every human view of a dataset's training groups.
    TrainViewScorer(train_view_scorer::TrainViewScorerArgs),
    /// Pose accuracy under a camera pitched down by θ (COCO keypoints).
    Robustness(robustness::RobustnessArgs),
    /// Patrol rounds on the built-in simulator (default world: the built-in home) or the robot.
    Patrol(patrol::PatrolArgs),
    /// Seeded simulated rounds with injected faults: every round docked or alerted, no collision, no alert lost.
    Soak(soak::SoakArgs),
    /// Synthetic copies of a labelled dataset as seen from the robot's 0.15 m camera.
    LowView(low_view::LowViewArgs),
    /// The footprint against the poses the real robot occupied: fraction collision-free and reachable from the dock.
    Reach(reach::ReachArgs),
    /// Send a test alert or retry the outbox.
    #[command(subcommand)]
    Alert(alert_cmd::AlertCommand),
    /// Seeded ArUco docking approaches in the simulator through the real detector (issue #14).
    #[cfg(feature = "opencv")]
    DockTrials(dock_trials::DockTrialsArgs),
    /// Watch a camera, video file, stream or image folder for falls (tracked, confirmed over time, alerted).
    Watch(watch::WatchArgs),
    /// omobot as a ROS 1 node: the fall detector on ROS topics, or the simulator as a ROS robot.
    #[cfg(feature = "ros1")]
    #[command(subcommand)]
    Ros(ros::RosCommand),
    /// Replay a ROS 1 bag through the fall detector and the localisation.
    #[cfg(feature = "ros1")]
    Replay(replay::ReplayArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Detect(args) => detect::run(args),
        Command::Bench(args) => bench::run(args),
        Command::FitMotors(args) => fit_motors::run(args),
        Command::Trajectory(args) => trajectory::run(args),
        Command::EvalFalls(args) => eval_falls::run(args),
        Command::TrainMlp(args) => train_mlp::run(args),
        Command::TrainViewScorer(args) => train_view_scorer::run(args),
        Command::Robustness(args) => robustness::run(args),
        Command::Patrol(args) => patrol::run(args),
        Command::Soak(args) => soak::run(args),
        Command::LowView(args) => low_view::run(args),
        Command::Reach(args) => reach::run(args),
        Command::Alert(cmd) => alert_cmd::run(cmd),
        #[cfg(feature = "opencv")]
        Command::DockTrials(args) => dock_trials::run(args),
        Command::Watch(args) => watch::run(args),
        #[cfg(feature = "ros1")]
        Command::Ros(cmd) => ros::run(cmd),
        #[cfg(feature = "ros1")]
        Command::Replay(args) => replay::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
