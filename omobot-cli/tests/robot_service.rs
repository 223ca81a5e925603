//! `omobot-robot` end to end on the simulator backend: the real binary with a short schedule,
//! `status`, `round` and bad commands over its socket, and SIGTERM / SIGINT during a round — exit
//! status 0, the motors braked to a standstill, the socket gone, and the alert raised before the
//! stop kept in the outbox (mail server down) or delivered (a real aiosmtpd server up).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[path = "../../omobot-alert/tests/support/mod.rs"]
mod support;

/// Every wait of these tests ends by this.
const TIMEOUT: Duration = Duration::from_secs(60);

/// A running `omobot-robot`, killed on drop.
struct Robot {
    child: Child,
    lines: Receiver<String>,
    stdout: Vec<String>,
    stderr: Arc<Mutex<String>>,
    socket: PathBuf,
}

/// A run configuration: the built-in home's kitchen only, no detector (nobody is seen, so every
/// round raises a "person not found" alert), the simulator paced to `sim_speed`.
fn write_config(dir: &Path, smtp_port: u16, sim_speed: f64) -> PathBuf {
    let cfg = dir.join("robot.toml");
    let text = format!(
        "backend = \"sim\"\n[alerts]\nto = [\"a@example.org\"]\nsmtp_url = \"smtp://127.0.0.1:{smtp_port}\"\n\
         [service]\nevery_s = 3600\nout_dir = {:?}\nsocket = {:?}\norder = [\"kitchen\"]\ndetector = false\n\
         sim_speed = {sim_speed}\nshutdown_grace_s = 2\n",
        dir.join("out"),
        dir.join("robot.sock"),
    );
    std::fs::write(&cfg, text).unwrap();
    cfg
}

impl Robot {
    fn start(cfg: &Path, socket: &Path) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_omobot-robot"))
            .arg("--config")
            .arg(cfg)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, lines) = std::sync::mpsc::channel();
        let out = BufReader::new(child.stdout.take().unwrap());
        std::thread::spawn(move || {
            for line in out.lines() {
                if tx.send(line.unwrap()).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let (mut err, keep) = (child.stderr.take().unwrap(), Arc::clone(&stderr));
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                keep.lock().unwrap().push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
        Self { child, lines, stdout: Vec::new(), stderr, socket: socket.to_path_buf() }
    }

    /// The first stdout line (from now) that satisfies `want`.
    fn wait_line(&mut self, want: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.stdout.push(line.clone());
                    if want(&line) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => panic!("timed out; stdout so far:\n{}\nstderr:\n{}", self.stdout.join("\n"), self.err()),
                Err(RecvTimeoutError::Disconnected) => panic!("exited; stdout:\n{}\nstderr:\n{}", self.stdout.join("\n"), self.err()),
            }
        }
    }

    fn err(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Sends one command line over the socket and reads the answer line.
    fn ask(&self, command: &str) -> String {
        let mut stream = UnixStream::connect(&self.socket).unwrap();
        stream.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        stream.write_all(command.as_bytes()).unwrap();
        stream.write_all(b"\n").unwrap();
        let mut answer = String::new();
        BufReader::new(stream).read_line(&mut answer).unwrap();
        answer.trim_end().to_string()
    }

    fn status(&self) -> serde_json::Value {
        let line = self.ask("status");
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("status is not JSON ({e}): {line}"))
    }

    /// Polls `status` until `want` says so of it.
    fn wait_status(&self, want: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let s = self.status();
            if want(&s) {
                return s;
            }
            assert!(Instant::now() < deadline, "timed out at status {s}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn signal(&self, name: &str) {
        // The shell's own `kill`, so no kill binary is needed.
        let sent = Command::new("sh").arg("-c").arg(format!("kill -{name} {}", self.child.id())).status().unwrap();
        assert!(sent.success());
    }

    /// Waits for the exit, then reads the rest of stdout.
    fn wait_exit(&mut self) -> ExitStatus {
        let deadline = Instant::now() + TIMEOUT;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(Instant::now() < deadline, "did not exit; stdout:\n{}", self.stdout.join("\n"));
            std::thread::sleep(Duration::from_millis(20));
        };
        while let Ok(line) = self.lines.recv_timeout(Duration::from_secs(5)) {
            self.stdout.push(line);
        }
        status
    }
}

impl Drop for Robot {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The id of the first alert the stdout lines raised (`  alert ID: headline: queued …`).
fn first_alert_id(stdout: &[String]) -> String {
    let line = stdout.iter().find(|l| l.starts_with("  alert ") && !l.contains("delivered")).expect("an alert was raised");
    line.trim_start().strip_prefix("alert ").unwrap().split(':').next().unwrap().to_string()
}

/// Starts the robot, waits for its first (scheduled) round, asks for a second over the socket and
/// returns once that one drives.
fn robot_in_its_second_round(dir: &Path, smtp_port: u16) -> Robot {
    let cfg = write_config(dir, smtp_port, 20.0);
    let mut robot = Robot::start(&cfg, &dir.join("robot.sock"));
    robot.wait_line(|l| l.starts_with("listening on"));
    assert!(robot.socket.exists());
    robot.wait_line(|l| l.starts_with("round 1: person_not_found"));
    let idle = robot.wait_status(|s| s["state"] == "idle");
    assert_eq!(idle["rounds_done"], 1, "{idle}");
    assert_eq!(idle["last_round"]["outcome"], "person_not_found", "{idle}");
    assert_eq!(idle["last_round"]["trigger"], "schedule", "{idle}");
    assert!(idle["battery_v"].as_f64().is_some_and(|v| v > 10.0), "{idle}");
    assert!(idle["next_round_in_s"].as_f64().is_some_and(|t| t > 3000.0), "{idle}");
    assert_eq!(robot.ask("round"), "ok: round requested");
    robot.wait_line(|l| l == "round 2 started (Request)");
    // Driving: off the dock, in the round.
    let driving = robot.wait_status(|s| s["round"] == 2 && s["on_dock"] == false);
    assert!(driving["state"] == "in_round" || driving["state"] == "docking", "{driving}");
    assert_eq!(driving["rounds_done"], 1, "{driving}");
    robot
}

/// What every stop during round 2 must leave: exit 0, the motors braked, no socket, no round log.
fn assert_clean_stop(robot: &mut Robot, dir: &Path) {
    let status = robot.wait_exit();
    let stdout = robot.stdout.join("\n");
    assert_eq!(status.code(), Some(0), "stdout:\n{stdout}\nstderr:\n{}", robot.err());
    assert!(stdout.contains("round 2 stopped unfinished"), "{stdout}");
    assert!(stdout.contains("motors stopped: last command vx 0.000 m/s, vy 0.000 m/s, wz 0.000 rad/s; wheels still"), "{stdout}");
    assert!(stdout.contains("stopped after 1 round(s)") && stdout.contains("round 2 interrupted"), "{stdout}");
    assert!(!robot.socket.exists(), "the socket file is left");
    let out = dir.join("out");
    assert!(out.join("round-1.json").is_file() && !out.join("round-2.json").exists());
}

#[test]
fn sigterm_during_a_round_stops_the_motors_and_keeps_the_alert_in_the_outbox() {
    let dir = tempfile::tempdir().unwrap();
    // Nobody listens on this port: the mail server is down, so round 1's alert waits.
    let mut robot = robot_in_its_second_round(dir.path(), support::free_port());
    let s = robot.status();
    assert_eq!(s["pending_alerts"], 1, "{s}");
    // The protocol: a running round is said so, bad commands get an error line, the connection stays.
    assert_eq!(robot.ask("round"), "busy: round 2 is running");
    assert!(robot.ask("dance").starts_with("error: unknown command \"dance\" (commands: status, round, stop"));
    assert!(robot.ask("").starts_with("error: empty command"));
    assert_eq!(robot.ask(&"x".repeat(300)), "error: command longer than 256 bytes");
    robot.signal("TERM");
    assert_clean_stop(&mut robot, dir.path());
    // The alert raised before the stop is in the outbox folder, and the stop said so.
    let id = first_alert_id(&robot.stdout);
    let outbox = dir.path().join("out/outbox");
    assert!(outbox.join(format!("{id}.json")).is_file(), "{id} not in {}", outbox.display());
    let kept = format!("alert {id} kept in {}", outbox.display());
    assert!(robot.stdout.iter().any(|l| l.starts_with(&kept)), "{}", robot.stdout.join("\n"));
    assert!(robot.stdout.iter().any(|l| l.ends_with("1 alert(s) kept in the outbox")), "{}", robot.stdout.join("\n"));
}

#[test]
fn sigint_during_a_round_with_the_mail_server_up_leaves_the_alert_delivered() {
    let dir = tempfile::tempdir().unwrap();
    let (port, mail) = (support::free_port(), dir.path().join("mail"));
    let Some(_server) = support::start_smtp(port, &mail, &[]) else { return };
    let mut robot = robot_in_its_second_round(dir.path(), port);
    robot.signal("INT");
    assert_clean_stop(&mut robot, dir.path());
    let id = first_alert_id(&robot.stdout);
    let record: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(mail.join("1.json")).unwrap()).unwrap();
    assert_eq!(record["rcpt_tos"], serde_json::json!(["a@example.org"]));
    assert!(!mail.join("2.json").exists());
    // Delivered, so nothing waits: the outbox holds no entry of it.
    assert!(!dir.path().join(format!("out/outbox/{id}.json")).exists());
    assert!(robot.stdout.iter().any(|l| l.ends_with("0 alert(s) kept in the outbox")), "{}", robot.stdout.join("\n"));
}

#[test]
fn stop_over_the_socket_between_rounds_and_clear_setup_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), support::free_port(), 20.0);
    // Something that is not a socket in the socket's place is an error and is left alone.
    std::fs::write(dir.path().join("robot.sock"), b"mine").unwrap();
    let taken = Command::new(env!("CARGO_BIN_EXE_omobot-robot")).arg("--config").arg(&cfg).output().unwrap();
    assert_eq!(taken.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&taken.stderr).contains("exists and is not a socket"), "{}", String::from_utf8_lossy(&taken.stderr));
    assert_eq!(std::fs::read(dir.path().join("robot.sock")).unwrap(), b"mine");
    std::fs::remove_file(dir.path().join("robot.sock")).unwrap();
    // A period below a second is refused before anything runs.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[service]\nevery_s = 0.1\n").unwrap();
    let refused = Command::new(env!("CARGO_BIN_EXE_omobot-robot")).arg("--config").arg(&bad).output().unwrap();
    assert_eq!(refused.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("between 1 s and 7 days"), "{}", String::from_utf8_lossy(&refused.stderr));
    // `stop` between rounds: the same clean stop, no round interrupted.
    let mut robot = Robot::start(&cfg, &dir.path().join("robot.sock"));
    robot.wait_line(|l| l.starts_with("round 1: "));
    robot.wait_status(|s| s["state"] == "idle");
    assert_eq!(robot.ask("stop"), "ok: stopping");
    assert_eq!(robot.wait_exit().code(), Some(0), "{}", robot.err());
    let stdout = robot.stdout.join("\n");
    assert!(stdout.contains("stopped after 1 round(s)") && !stdout.contains("interrupted"), "{stdout}");
    assert!(stdout.contains("wheels still"), "{stdout}");
    assert!(!robot.socket.exists());
}
