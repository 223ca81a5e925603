//! The fault-injected soak: seeded simulated rounds with the simulator's faults
//! ([`FaultRates`]) and a mail server that is sometimes down (a closed port: connection refused)
//! or silent (a socket that accepts and never answers: the send times out), all through the real
//! runner, courier and sinks. It checks what a home robot must never do: end a round neither docked
//! nor alerted, collide, or lose an alert (raised = delivered + kept). A robot stranded away from its
//! dock raises an alert; the soak then plays the responder and carries it back (counted).

use std::collections::{BTreeMap, BTreeSet};
use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use omobot_alert::{CourierEvent, Enqueued, MailSettings, SinkError, SinkFactory, SinkSpec, SmtpSink, sink_for};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::runner::{PatrolRunner, RoundSummary, RunnerConfig, RunnerError, RunnerOptions};
use crate::sim::Collision;
use crate::sim_faults::{FaultCounts, FaultRates};

/// A round "ends docked" when the robot truly stands this close to its dock (or home), metres —
/// the mission's goal tolerance; the last centimetres onto the contacts are the docking's job.
pub const DOCKED_WITHIN_M: f64 = 0.3;

/// The most rounds one soak runs.
pub const MAX_SOAK_ROUNDS: usize = 100_000;

/// What a soak runs.
#[derive(Clone)]
pub struct SoakConfig {
    /// Rounds, 1..=[`MAX_SOAK_ROUNDS`].
    pub rounds: usize,
    /// Seed of the simulator, its faults and the mail faults.
    pub seed: u64,
    /// The simulator's faults.
    pub faults: FaultRates,
    /// Chance that a delivery finds the mail server down.
    pub smtp_down_p: f64,
    /// Chance that a delivery finds the mail server silent.
    pub smtp_silent_p: f64,
    /// Timeout of deliveries to the silent server, seconds.
    pub smtp_timeout_s: f64,
    /// Simulated seconds between rounds (charging when docked).
    pub between_rounds_s: f64,
    /// The run (world, images, detector, responders, output folder).
    pub options: RunnerOptions,
}

impl SoakConfig {
    /// `rounds` rounds of `options` with the soak's fault mix, the server down 10 % and silent 5 %
    /// of the time, 60 s between rounds.
    pub fn new(rounds: usize, seed: u64, options: RunnerOptions) -> Self {
        Self {
            rounds,
            seed,
            faults: FaultRates::soak(),
            smtp_down_p: 0.10,
            smtp_silent_p: 0.05,
            smtp_timeout_s: 0.5,
            between_rounds_s: 60.0,
            options,
        }
    }
}

/// What a soak found.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SoakReport {
    /// Rounds run.
    pub rounds: usize,
    /// Rounds by outcome name.
    pub outcomes: BTreeMap<String, usize>,
    /// Rounds after which the robot was stranded away from its dock (it raised an alert) and a
    /// responder carried it back.
    pub carried_back: Vec<usize>,
    /// Rounds that ended neither on the dock nor with an alert raised.
    pub neither_docked_nor_alerted: Vec<usize>,
    /// Collisions of the true body with the layout or a person.
    pub collisions: usize,
    /// The rounds in which collisions happened, with how many.
    pub collision_rounds: Vec<(usize, usize)>,
    /// The first collisions.
    pub collision_log: Vec<Collision>,
    /// New alerts queued (repeats merged into a waiting alert not counted).
    pub alerts_raised: usize,
    /// Repeats merged into a waiting alert.
    pub alerts_merged: usize,
    /// Alerts that could not be raised at all (the error each gave).
    pub alerts_refused: Vec<String>,
    /// Alerts kept in the fallback folder or memory because the outbox could not be written.
    pub alerts_degraded: usize,
    /// Raised alerts delivered.
    pub delivered: usize,
    /// Raised alerts kept on disk at the end.
    pub kept: usize,
    /// Raised alerts neither delivered nor kept (must be 0).
    pub lost: Vec<String>,
    /// Failed delivery attempts (each retried).
    pub failed_attempts: usize,
    /// Deliveries that met the server down, and silent.
    pub smtp_down: usize,
    /// See `smtp_down`.
    pub smtp_silent: usize,
    /// Faults the simulator injected.
    pub faults: FaultCounts,
    /// Simulated time, seconds.
    pub sim_s: f64,
    /// Wall-clock time, seconds.
    pub wall_s: f64,
}

impl SoakReport {
    /// Every round docked or alerted, no collision, no alert refused or lost.
    pub fn passed(&self) -> bool {
        self.neither_docked_nor_alerted.is_empty() && self.collisions == 0 && self.alerts_refused.is_empty() && self.lost.is_empty()
    }
}

/// A mail server that is sometimes down or silent, on real sockets of 127.0.0.1.
struct FaultyMail {
    closed_port: u16,
    silent: TcpListener,
    rng: Mutex<ChaCha8Rng>,
    down_p: f64,
    silent_p: f64,
    timeout_s: f64,
    counts: Mutex<(usize, usize)>,
}

impl FaultyMail {
    fn start(seed: u64, down_p: f64, silent_p: f64, timeout_s: f64) -> Result<Self, std::io::Error> {
        let closed_port = TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
        let silent = TcpListener::bind("127.0.0.1:0")?;
        Ok(Self {
            closed_port,
            silent,
            rng: Mutex::new(ChaCha8Rng::seed_from_u64(seed ^ 0x0a11_fa17)),
            down_p,
            silent_p,
            timeout_s,
            counts: Mutex::new((0, 0)),
        })
    }

    fn sink(&self, spec: &SinkSpec) -> Result<Box<dyn omobot_alert::AlertSink + Send>, SinkError> {
        let draw: f64 = self.rng.lock().unwrap_or_else(std::sync::PoisonError::into_inner).random_range(0.0..1.0);
        let port = if draw < self.down_p {
            self.counts.lock().unwrap_or_else(std::sync::PoisonError::into_inner).0 += 1;
            self.closed_port
        } else if draw < self.down_p + self.silent_p {
            self.counts.lock().unwrap_or_else(std::sync::PoisonError::into_inner).1 += 1;
            self.silent.local_addr().map_or(self.closed_port, |a| a.port())
        } else {
            return sink_for(spec);
        };
        let mail = MailSettings::parse(&spec.from, &spec.to)?;
        Ok(Box::new(SmtpSink::from_url(&format!("smtp://127.0.0.1:{port}"), None, mail, None, self.timeout_s)?))
    }
}

/// Runs the soak, calling `progress` after each round with its number and summary.
pub fn run_soak(
    config: &RunnerConfig,
    soak: SoakConfig,
    mut progress: impl FnMut(usize, &RoundSummary),
) -> Result<SoakReport, RunnerError> {
    if !(1..=MAX_SOAK_ROUNDS).contains(&soak.rounds) {
        return Err(RunnerError::InvalidOption("a soak runs 1..=100000 rounds"));
    }
    let p_ok = |p: f64| p.is_finite() && (0.0..=1.0).contains(&p);
    if !(p_ok(soak.smtp_down_p) && p_ok(soak.smtp_silent_p) && soak.smtp_down_p + soak.smtp_silent_p <= 1.0) {
        return Err(RunnerError::InvalidOption("the mail fault chances must be in [0, 1] and add up to at most 1"));
    }
    if !(soak.smtp_timeout_s.is_finite() && soak.smtp_timeout_s > 0.0 && soak.smtp_timeout_s <= 60.0) {
        return Err(RunnerError::InvalidOption("the mail timeout must be in (0, 60] s"));
    }
    if !(soak.between_rounds_s.is_finite() && (0.0..=86_400.0).contains(&soak.between_rounds_s)) {
        return Err(RunnerError::InvalidOption("the time between rounds must be in [0, 86400] s"));
    }
    let wall = Instant::now();
    let mail = FaultyMail::start(soak.seed, soak.smtp_down_p, soak.smtp_silent_p, soak.smtp_timeout_s)
        .map_err(|source| RunnerError::Write { path: PathBuf::from("127.0.0.1 (soak mail sockets)"), source })?;
    let mail = Arc::new(mail);
    let factory_mail = Arc::clone(&mail);
    let factory: SinkFactory = Arc::new(move |spec: &SinkSpec| factory_mail.sink(spec));
    let mut options = soak.options;
    options.seed = soak.seed;
    options.sim_faults = soak.faults;
    options.sink_factory = Some(factory);
    let mut runner = PatrolRunner::new(config, options)?;
    let mut report = SoakReport { rounds: soak.rounds, ..SoakReport::default() };
    let mut raised: BTreeSet<String> = BTreeSet::new();
    let mut delivered: BTreeSet<String> = BTreeSet::new();
    let mut count_events = |events: Vec<CourierEvent>, report: &mut SoakReport| {
        for e in events {
            match e {
                CourierEvent::Delivered { id, .. } => {
                    delivered.insert(id);
                }
                CourierEvent::Failed { .. } => report.failed_attempts += 1,
                CourierEvent::Unreadable { .. } => {}
            }
        }
    };
    let started_s = runner.sim().map_or(0.0, crate::backend::RobotBackend::time_s);
    let mut collisions_before = 0;
    for round in 1..=soak.rounds {
        let summary = runner.run_round()?;
        let collisions = runner.sim().map_or(0, |s| s.collisions);
        if collisions > collisions_before {
            report.collision_rounds.push((round, collisions - collisions_before));
            collisions_before = collisions;
        }
        let mut alerted = false;
        for (alert, result) in &summary.alerts {
            match result {
                Ok(r) => {
                    alerted = true;
                    report.alerts_degraded += usize::from(r.is_degraded());
                    match &r.enqueued {
                        Enqueued::Queued(id) => {
                            raised.insert(id.clone());
                        }
                        Enqueued::Suppressed(_) => report.alerts_merged += 1,
                    }
                }
                Err(why) => report.alerts_refused.push(format!("{}: {why}", alert.id)),
            }
        }
        let docked = runner.sim().is_some_and(|sim| {
            let (pose, dock) = (sim.true_pose(), sim.world().landmarks.dock.or(sim.world().landmarks.home));
            dock.is_some_and(|d| (pose.x_m - d.x).hypot(pose.y_m - d.y) <= DOCKED_WITHIN_M)
        });
        if !(docked || alerted) {
            report.neither_docked_nor_alerted.push(round);
        }
        *report.outcomes.entry(summary.report.outcome.name().to_string()).or_default() += 1;
        // Stranded (its alert went out): the responder who got it carries the robot home.
        if summary.report.stranded.is_some() && alerted && runner.carry_to_dock() {
            report.carried_back.push(round);
        }
        count_events(summary.deliveries.clone(), &mut report);
        progress(round, &summary);
        runner.idle(soak.between_rounds_s)?;
    }
    runner.wait_for_alerts(Duration::from_secs_f64(soak.smtp_timeout_s * 4.0 + 10.0));
    count_events(runner.deliveries(), &mut report);
    if let Some(sim) = runner.sim() {
        report.collisions = sim.collisions;
        report.collision_log = sim.collision_log.clone();
        report.faults = sim.fault_counts();
        report.sim_s = crate::backend::RobotBackend::time_s(sim) - started_s;
    }
    let mut left = runner.finish(Duration::from_secs_f64(soak.smtp_timeout_s * 2.0 + 2.0));
    count_events(std::mem::take(&mut left.events), &mut report);
    let kept: BTreeSet<String> = left.kept.into_iter().map(|(_, id)| id).collect();
    report.alerts_raised = raised.len();
    report.delivered = raised.intersection(&delivered).count();
    report.kept = raised.intersection(&kept).count();
    report.lost = raised.iter().filter(|id| !delivered.contains(*id) && !kept.contains(*id)).cloned().collect();
    report.lost.extend(left.unsaved.into_iter().map(|a| a.id));
    let counts = *mail.counts.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    (report.smtp_down, report.smtp_silent) = counts;
    report.wall_s = wall.elapsed().as_secs_f64();
    Ok(report)
}
