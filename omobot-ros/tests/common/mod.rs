//! Shared pieces of the ROS integration tests: finding Debian's ROS tools (required in CI),
//! a `roscore` on 127.0.0.1 at a free port (killed on drop), and bounded child processes.

#![allow(dead_code, clippy::print_stderr, clippy::unwrap_used, clippy::expect_used)]

use std::io::Read;
use std::net::TcpListener;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The workspace's test helpers (data folder, CI requirements).
#[path = "../../../tests/common/mod.rs"]
pub mod workspace;

/// The system Python that has rospy and rosbag (Debian's python3, not a venv's).
pub const PYTHON: &str = "/usr/bin/python3";

#[allow(unused_imports)] // not every test binary needs it
pub use workspace::root;

/// A Python helper of `tests/py`.
pub fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py").join(name)
}

/// The first photo of the Kaggle fall dataset's validation split named `fall…` that `detector`
/// itself judges fallen (at most 20 tried): the ROS path must then give the same verdict.
pub fn fall_photo(detector: &mut omobot_vision::FallDetector) -> PathBuf {
    let dir = workspace::data_dir().expect("the shared data folder (set OMOBOT_DATA)").join("falls/kaggle/fall_dataset/images/val");
    let mut photos: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e} (set OMOBOT_DATA)", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("fall") && n.ends_with(".jpg")))
        .collect();
    photos.sort();
    photos
        .into_iter()
        .take(20)
        .find(|p| detector.detect(&omobot_vision::load_rgb(p).unwrap(), None).unwrap().verdict() == Some(true))
        .expect("none of the first 20 fall photos is judged fallen")
}

/// Whether the ROS tools are here: in CI (CI=true) their absence fails the test; elsewhere the
/// test is skipped with the reason printed.
pub fn ros_tools() -> bool {
    let have =
        |cmd: &str| Command::new("sh").arg("-c").arg(format!("command -v {cmd}")).stdout(Stdio::null()).status().is_ok_and(|s| s.success());
    let python = Command::new(PYTHON)
        .args(["-c", "import rospy, rosbag, sensor_msgs.msg, nav_msgs.msg, std_msgs.msg, tf2_msgs.msg"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    let ok = have("roscore") && have("rostopic") && python;
    if !ok {
        let reason = "roscore, rostopic or /usr/bin/python3 with rospy/rosbag missing (apt-get install ros-core python3-rospy python3-rosbag …, see .ci/run)";
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI must have the ROS tools: {reason}");
        eprintln!("skipped: {reason}");
    }
    ok
}

/// Like [`ros_tools`] but only Python's rosbag is needed.
pub fn rosbag_python() -> bool {
    let ok = Command::new(PYTHON)
        .args(["-c", "import rosbag, sensor_msgs.msg, nav_msgs.msg, std_msgs.msg, tf2_msgs.msg"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        let reason = "/usr/bin/python3 with rosbag missing (apt-get install python3-rosbag …, see .ci/run)";
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI must have python3-rosbag: {reason}");
        eprintln!("skipped: {reason}");
    }
    ok
}

/// A free TCP port on 127.0.0.1.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A `roscore` on 127.0.0.1 in its own process group, stopped (the whole group) on drop.
pub struct RosCore {
    child: Child,
    /// `http://127.0.0.1:PORT`.
    pub uri: String,
    _home: tempfile::TempDir,
}

impl RosCore {
    /// Starts roscore at a free port and waits (at most 40 s) until the master answers.
    pub fn start() -> Self {
        let home = tempfile::tempdir().unwrap();
        let port = free_port();
        let uri = format!("http://127.0.0.1:{port}");
        let child = Command::new("roscore")
            .args(["-p", &port.to_string()])
            .env("ROS_MASTER_URI", &uri)
            .env("ROS_IP", "127.0.0.1")
            .env("ROS_HOME", home.path())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .expect("starting roscore");
        let core = Self { child, uri, _home: home };
        let deadline = Instant::now() + Duration::from_secs(40);
        loop {
            let out = core.command("rosparam").args(["get", "/rosdistro"]).stderr(Stdio::null()).output().unwrap();
            if out.status.success() {
                break;
            }
            assert!(Instant::now() < deadline, "roscore did not answer within 40 s");
            std::thread::sleep(Duration::from_millis(300));
        }
        core
    }

    /// A command talking to this master over loopback.
    pub fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("ROS_MASTER_URI", &self.uri).env("ROS_IP", "127.0.0.1").env("ROS_HOME", self._home.path()).stdin(Stdio::null());
        c
    }
}

impl Drop for RosCore {
    fn drop(&mut self) {
        let pgid = self.child.id();
        let _ = Command::new("kill").args(["-INT", "--", &format!("-{pgid}")]).stderr(Stdio::null()).status();
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = Command::new("kill").args(["-KILL", "--", &format!("-{pgid}")]).stderr(Stdio::null()).status();
        let _ = self.child.wait();
    }
}

/// Runs `command` to its end, at most `timeout` (then killed and the test fails); returns its
/// stdout (stderr is printed on failure).
pub fn run_bounded(mut command: Command, timeout: Duration) -> String {
    let mut child = command.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawning a ROS tool");
    let mut stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let out_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stdout.read_to_string(&mut s);
        s
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let deadline = Instant::now() + timeout;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = out_reader.join().unwrap();
    let err = err_reader.join().unwrap();
    match status {
        Some(s) if s.success() => out,
        Some(s) => panic!("{command:?} failed ({s}):\n{err}\n{out}"),
        None => panic!("{command:?} did not finish within {timeout:?}:\n{err}\n{out}"),
    }
}
