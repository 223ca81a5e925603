//! `omobot-robot --config robot.toml`: the robot service, the long-running process the robot starts
//! at boot (`config/omobot-robot.service`). Rounds run on the schedule of the configuration's
//! `[service]` section and when asked for on its local socket (`round`; `status` answers one JSON
//! line, `stop` stops). SIGTERM or SIGINT stop it: the motors first, then the alert courier, which
//! keeps every undelivered alert in the outbox; a second signal exits at once (status 1). The
//! service is [`omobot_patrol::RobotService`]; this maps the arguments, registers the signals and
//! prints a line per round and what the stop left.
//!
//! On the hardware backend, `[hardware] camera_dir` names the camera: a folder a capture process
//! writes into (the newest image is read), or a V4L2 device (`/dev/video0`), a video file or an
//! `rtsp://` / `http://` stream, read through omobot-stream's capture (newest frame, reopened
//! with backoff; OpenCV, the `opencv` feature).
//!
//! Exit status: 0 after a stop, 1 on an error, 2 after a stop that could save an alert nowhere.
#![allow(clippy::print_stdout, clippy::print_stderr)]

#[path = "../round_print.rs"]
mod round_print;
#[path = "../sim_world.rs"]
mod sim_world;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context;
use clap::Parser;
use omobot_patrol::{PatrolRunner, RobotService, RunnerBackend, RunnerConfig, ServiceError, ServiceEvent, ServiceReport};
use signal_hook::consts::{SIGINT, SIGTERM};

use crate::round_print::{print_deliveries, print_round, print_shutdown};
use crate::sim_world::SimWorldArgs;

/// The Omobot robot service: patrol rounds on a schedule and on request, until SIGTERM.
#[derive(Parser)]
#[command(name = "omobot-robot", version, about)]
struct Cli {
    #[command(flatten)]
    world: SimWorldArgs,
    /// The socket's path (default: [service] socket, else OUT/robot.sock).
    #[arg(long)]
    socket: Option<PathBuf>,
    /// Output folder (default: [service] out_dir, else out/robot).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let (mut config, world, images) = cli.world.load()?;
    if let Some(socket) = cli.socket {
        config.service.socket = Some(socket);
    }
    if let Some(out) = cli.out {
        config.service.out_dir = out;
    }
    config.service.validate()?;
    let runner = PatrolRunner::new(&config, config.service.runner_options(world, images))?;
    plug_camera(&runner, &config)?;
    let service = RobotService::new(runner, &config.service)?;
    let stop = service.stop_flag();
    for signal in [SIGTERM, SIGINT] {
        // The handlers only set the flag; a second signal while it is set exits at once.
        signal_hook::flag::register_conditional_shutdown(signal, 1, Arc::clone(&stop)).context("registering the signal handlers")?;
        signal_hook::flag::register(signal, Arc::clone(&stop)).context("registering the signal handlers")?;
    }
    let report = match service.run(print_event) {
        Ok(report) => report,
        Err(ServiceError::RoundFailed { round, source, report }) => {
            print_report(&report);
            return Err(anyhow::Error::new(*source).context(format!("round {round} failed; the service stopped")));
        }
        Err(e) => return Err(e.into()),
    };
    print_report(&report);
    Ok(if report.shutdown.unsaved.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(2) })
}

/// On the hardware backend, opens the camera `[hardware] camera_dir` names when it is not a
/// folder (the backend reads a folder itself) and plugs it into the backend.
fn plug_camera(runner: &PatrolRunner, config: &RunnerConfig) -> anyhow::Result<()> {
    let RunnerBackend::Hardware(hw) = runner.patrol().backend() else { return Ok(()) };
    let camera = config.hardware.camera_dir.as_deref();
    if omobot_stream::plug_robot_camera(hw, camera).context("opening the robot's camera ([hardware] camera_dir)")? {
        println!("camera: {} through the capture", camera.map(|c| c.display().to_string()).unwrap_or_default());
    }
    Ok(())
}

fn print_event(event: ServiceEvent<'_>) {
    match event {
        ServiceEvent::Listening { socket } => println!("listening on {} (commands: status, round, stop)", socket.display()),
        ServiceEvent::RoundStarted { round, trigger } => println!("round {round} started ({trigger:?})"),
        ServiceEvent::RoundFinished { summary, .. } => print_round(summary, false),
        ServiceEvent::RoundStopped { round } => println!("round {round} stopped unfinished (no round log)"),
        ServiceEvent::Deliveries(events) => print_deliveries(events),
        ServiceEvent::Stopping => println!("stopping: the motors first, then the alerts"),
    }
}

fn print_report(report: &ServiceReport) {
    let c = &report.last_command;
    let still = if report.wheels_still { "wheels still" } else { "WHEELS NOT STILL" };
    println!("motors stopped: last command vx {:.3} m/s, vy {:.3} m/s, wz {:.3} rad/s; {still}", c.vx_m_s, c.vy_m_s, c.wz_rad_s);
    if let Some(e) = &report.brake_error {
        eprintln!("the final braking failed: {}", omobot_alert::error_chain(e));
    }
    print_shutdown(&report.shutdown);
    let interrupted = report.interrupted_round.map_or(String::new(), |r| format!(", round {r} interrupted"));
    println!(
        "stopped after {} round(s) in {:.1} s{interrupted}; {} alert(s) kept in the outbox",
        report.rounds_done,
        report.uptime_s,
        report.shutdown.kept.len()
    );
}
