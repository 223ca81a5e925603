//! `omobot watch SOURCE`: fall watching on a camera, a video file, a stream or an image folder
//! through [`omobot_stream::watch`]; events are printed as JSON lines on stdout, fall alerts go
//! into `OUT/outbox` and are sent beside the watch (default: `.eml` files in `OUT/alerts`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::Context;
#[cfg(not(feature = "opencv"))]
use anyhow::bail;
use clap::Args;
use omobot_patrol::AlertSection;
use omobot_stream::{CaptureConfig, CourierAlerts, FrameMode, Outputs, ReconnectPolicy, SaveFrames, SourceSpec, WatchConfig};
use omobot_vision::{FallConfirmConfig, TrackerConfig};

use crate::cli_args::ModelArgs;

#[derive(Args)]
pub struct WatchArgs {
    /// What to watch: /dev/videoN (or N), a video file, an rtsp:// or http(s):// URL, or an
    /// image folder. Cameras, files and URLs need the build's `opencv` feature.
    source: String,
    #[command(flatten)]
    detector: ModelArgs,
    /// Process every frame (offline analysis) instead of only the newest (live watching, where
    /// a file or folder is paced at its frame rate and frames the detector cannot keep up with
    /// are dropped).
    #[arg(long)]
    every_frame: bool,
    /// Keep watching an image folder for new images after the last one.
    #[arg(long)]
    follow: bool,
    /// Frame rate of an image folder.
    #[arg(long, default_value_t = 10.0)]
    folder_fps: f64,
    /// A person judged fallen this long without an upright verdict is a fall, seconds.
    #[arg(long, default_value_t = 2.0)]
    min_fallen_s: f64,
    /// Also a fall: judged fallen in K of the last M frames.
    #[arg(long, num_args = 2, value_names = ["K", "M"])]
    k_of_m: Option<Vec<usize>>,
    /// The same person is not reported again for this long, seconds.
    #[arg(long, default_value_t = 300.0)]
    track_cooldown_s: f64,
    /// No one is reported again for this long after a fall, seconds.
    #[arg(long, default_value_t = 60.0)]
    cooldown_s: f64,
    /// A track keeps its id through this many frames without its person.
    #[arg(long, default_value_t = 15)]
    max_missed: u32,
    /// No frame for this long is a stall, seconds.
    #[arg(long, default_value_t = 5.0)]
    stall_s: f64,
    /// Stalls in a row before giving up.
    #[arg(long, default_value_t = 3)]
    max_stalls: u32,
    /// Reopen attempts for a camera or stream that fails (waits double from 0.5 s to 8 s).
    #[arg(long, default_value_t = 8)]
    reconnect_attempts: u32,
    /// Stop after this many frames.
    #[arg(long)]
    max_frames: Option<u64>,
    /// Print an event for every frame (its tracks and verdicts).
    #[arg(long)]
    frame_events: bool,
    /// Print statistics this often, seconds.
    #[arg(long, default_value_t = 10.0)]
    stats_every_s: f64,
    /// Write the annotated video here (MJPG; `.avi`); needs the `opencv` feature.
    #[arg(long)]
    video: Option<PathBuf>,
    /// Frame rate of the annotated video (default: the folder's rate, else 25).
    #[arg(long)]
    video_fps: Option<f64>,
    /// Save the annotated frames of falls here (every frame with --save-all-frames).
    #[arg(long)]
    save_frames: Option<PathBuf>,
    /// Save every annotated frame, not only the falls'.
    #[arg(long, requires = "save_frames")]
    save_all_frames: bool,
    /// Alert recipients (default: responder@localhost).
    #[arg(long = "alert-to")]
    alert_to: Vec<String>,
    /// SMTP server URL (default: `.eml` files in OUT/alerts).
    #[arg(long)]
    smtp_url: Option<String>,
    /// Raise no alerts (events only).
    #[arg(long)]
    no_alerts: bool,
    /// Output folder: `outbox/`, `alerts/`.
    #[arg(long, default_value = "out/watch")]
    out: PathBuf,
}

#[cfg(feature = "opencv")]
fn video_writer(path: &std::path::Path, fps: f64) -> anyhow::Result<Box<dyn omobot_stream::FrameWriter>> {
    Ok(Box::new(omobot_stream::VideoFile::create(path, fps)?))
}

#[cfg(not(feature = "opencv"))]
fn video_writer(_path: &std::path::Path, _fps: f64) -> anyhow::Result<Box<dyn omobot_stream::FrameWriter>> {
    bail!("--video needs OpenCV: rebuild omobot-cli with the cargo feature `opencv`")
}

pub fn run(args: WatchArgs) -> anyhow::Result<ExitCode> {
    let source = SourceSpec::parse(&args.source, args.follow);
    let k_of_m = args.k_of_m.as_ref().map(|v| (v[0], v[1]));
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).context("registering the signal handlers")?;
    }
    let config = WatchConfig {
        capture: CaptureConfig {
            mode: if args.every_frame { FrameMode::Every } else { FrameMode::Newest },
            stall_s: args.stall_s,
            max_stalls: args.max_stalls,
            reconnect: ReconnectPolicy { max_attempts: args.reconnect_attempts, ..ReconnectPolicy::default() },
            ..CaptureConfig::default()
        },
        folder_fps: args.folder_fps,
        tracker: TrackerConfig { max_missed_frames: args.max_missed, ..TrackerConfig::default() },
        confirm: FallConfirmConfig {
            min_fallen_s: Some(args.min_fallen_s),
            k_of_m,
            track_cooldown_s: args.track_cooldown_s,
            global_cooldown_s: args.cooldown_s,
        },
        max_frames: args.max_frames,
        frame_events: args.frame_events,
        stats_every_s: args.stats_every_s,
        stop: Some(stop),
    };
    config.confirm.validate().context("--min-fallen-s / --k-of-m / cooldowns")?;
    let mut detector = args.detector.detector()?;

    let courier = if args.no_alerts {
        None
    } else {
        // The route and outbox `omobot patrol` uses (no fallback folder but the default).
        let section = AlertSection { to: args.alert_to.clone(), smtp_url: args.smtp_url.clone() };
        let (courier, route) = section.start(&args.out, None, None).context("--alert-to / --smtp-url / starting the alert sender")?;
        Some((courier, route))
    };
    let video_fps = args.video_fps.unwrap_or(if matches!(source, SourceSpec::Folder { .. }) { args.folder_fps } else { 25.0 });
    let video = args.video.as_deref().map(|p| video_writer(p, video_fps)).transpose()?;
    let mut stdout = std::io::stdout().lock();
    let mut outputs = Outputs {
        json: Some(&mut stdout),
        alerts: courier.as_ref().map(|(c, route)| CourierAlerts { courier: c.handle(), route: route.clone() }),
        video,
        frames_dir: args.save_frames.clone(),
        save_frames: match (&args.save_frames, args.save_all_frames) {
            (None, _) => SaveFrames::None,
            (Some(_), false) => SaveFrames::Falls,
            (Some(_), true) => SaveFrames::All,
        },
    };
    let result = omobot_stream::watch(&source, &mut detector, &config, &mut outputs);
    drop(outputs);
    if let Some((courier, _)) = courier {
        let report = courier.shutdown(Duration::from_secs(10));
        for (path, why) in &report.kept {
            eprintln!("alert kept for a later run at {} ({why})", path.display());
        }
        for alert in &report.unsaved {
            eprintln!("alert {} could not be saved", alert.id);
        }
    }
    let summary = result.with_context(|| format!("watching {source}"))?;
    eprintln!(
        "{} frames ({} read, {} dropped), {:.1} fps, latency {:.0} ms mean / {:.0} ms max, {} tracks, {} falls",
        summary.stats.frames,
        summary.stats.capture.read,
        summary.stats.capture.dropped,
        summary.stats.fps,
        summary.stats.latency_ms_mean,
        summary.stats.latency_ms_max,
        summary.tracks_started,
        summary.falls.len()
    );
    Ok(ExitCode::SUCCESS)
}
