//! The robot service's local socket: a Unix domain socket at the configured path, one command a
//! line (at most [`MAX_COMMAND_BYTES`], newline included), one answer line each:
//!
//! - `status` → the [`crate::ServiceStatus`] as one JSON object;
//! - `round` → `ok: round requested` (it starts within a fraction of a second), or
//!   `busy: round N is running`;
//! - `stop` → `ok: stopping` (as SIGTERM);
//! - `help` → the commands; anything else → `error: …`.
//!
//! A stale socket file (no one answers) is replaced; a live one or a file that is not a socket is
//! an error. The socket is made `0660`; it is removed when the service ends. Connections are
//! served one at a time, each with read and write timeouts and a bounded number of commands.

use std::io::{BufRead, BufReader, ErrorKind, Read, Write};
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::service::{MAX_COMMAND_BYTES, RoundRequest, ServiceError, ServiceHandle};

/// How long a connection may stay silent (or not read its answer), seconds.
const CONNECTION_TIMEOUT: Duration = Duration::from_secs(5);
/// At most this many commands are answered on one connection.
const MAX_COMMANDS_PER_CONNECTION: usize = 64;
/// The accept loop looks at its close flag this often.
const ACCEPT_POLL: Duration = Duration::from_millis(20);
/// The commands, as `help` and errors list them.
const COMMANDS: &str = "commands: status, round, stop, help";

/// The socket and the thread answering on it.
pub(crate) struct SocketServer {
    path: PathBuf,
    /// Device and inode of the socket file made, so only that file is removed.
    identity: Option<(u64, u64)>,
    closing: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

fn socket_err(path: &Path) -> impl Fn(std::io::Error) -> ServiceError + '_ {
    move |source| ServiceError::Socket { path: path.to_path_buf(), source }
}

/// Makes room for the socket at `path`: a stale socket is removed, anything else is an error.
fn clear_stale(path: &Path) -> Result<(), ServiceError> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(socket_err(path)(e)),
    };
    if !meta.file_type().is_socket() {
        return Err(ServiceError::SocketPathTaken { path: path.to_path_buf() });
    }
    if UnixStream::connect(path).is_ok() {
        return Err(ServiceError::AlreadyRunning { path: path.to_path_buf() });
    }
    std::fs::remove_file(path).map_err(socket_err(path))
}

impl SocketServer {
    /// Binds the socket at `path` (making its folder) and answers on it for `handle`.
    pub(crate) fn bind(path: &Path, handle: ServiceHandle) -> Result<Self, ServiceError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(socket_err(path))?;
        }
        clear_stale(path)?;
        let listener = UnixListener::bind(path).map_err(socket_err(path))?;
        let mut server = Self { path: path.to_path_buf(), identity: None, closing: Arc::new(AtomicBool::new(false)), thread: None };
        let meta = std::fs::symlink_metadata(path).map_err(socket_err(path))?;
        server.identity = Some((meta.dev(), meta.ino()));
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o660)).map_err(socket_err(path))?;
        listener.set_nonblocking(true).map_err(socket_err(path))?;
        let closing = Arc::clone(&server.closing);
        let thread = std::thread::Builder::new()
            .name("robot-socket".into())
            .spawn(move || accept_loop(&listener, &handle, &closing))
            .map_err(socket_err(path))?;
        server.thread = Some(thread);
        Ok(server)
    }

    /// Stops answering and removes the socket file.
    pub(crate) fn close(mut self) {
        self.shut();
    }

    fn shut(&mut self) {
        self.closing.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Some(id) = self.identity.take()
            && std::fs::symlink_metadata(&self.path).is_ok_and(|m| (m.dev(), m.ino()) == id)
        {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

impl Drop for SocketServer {
    fn drop(&mut self) {
        self.shut();
    }
}

fn accept_loop(listener: &UnixListener, handle: &ServiceHandle, closing: &AtomicBool) {
    while !closing.load(Ordering::SeqCst) {
        match listener.accept() {
            // A client that misbehaves only loses its own connection.
            Ok((stream, _)) => {
                let _ = serve_connection(stream, handle);
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock || e.kind() == ErrorKind::Interrupted => std::thread::sleep(ACCEPT_POLL),
            // E.g. out of file descriptors: wait, and try again.
            Err(_) => std::thread::sleep(ACCEPT_POLL),
        }
    }
}

fn serve_connection(stream: UnixStream, handle: &ServiceHandle) -> std::io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(CONNECTION_TIMEOUT))?;
    stream.set_write_timeout(Some(CONNECTION_TIMEOUT))?;
    let mut writer = stream.try_clone()?;
    let mut reader = BufReader::new(stream);
    for _ in 0..MAX_COMMANDS_PER_CONNECTION {
        let mut line = Vec::new();
        let n = reader.by_ref().take(MAX_COMMAND_BYTES as u64).read_until(b'\n', &mut line)?;
        if n == 0 {
            break;
        }
        if line.last() != Some(&b'\n') && n == MAX_COMMAND_BYTES {
            writeln!(writer, "error: command longer than {MAX_COMMAND_BYTES} bytes")?;
            break;
        }
        let answer = match std::str::from_utf8(&line) {
            Ok(text) => answer(text, handle),
            Err(_) => "error: the command is not UTF-8 text".to_string(),
        };
        writeln!(writer, "{answer}")?;
    }
    writer.flush()
}

/// The answer line (without its newline) to one command line.
pub(crate) fn answer(line: &str, handle: &ServiceHandle) -> String {
    match line.trim() {
        "status" => serde_json::to_string(&handle.status()).unwrap_or_else(|e| format!("error: status: {e}")),
        "round" => match handle.request_round() {
            RoundRequest::Queued => "ok: round requested".into(),
            RoundRequest::Running { round } => format!("busy: round {round} is running"),
            RoundRequest::Stopping => "error: the service is stopping".into(),
        },
        "stop" => {
            handle.request_stop();
            "ok: stopping".into()
        }
        "help" => COMMANDS.into(),
        "" => format!("error: empty command ({COMMANDS})"),
        other => format!("error: unknown command {other:?} ({COMMANDS})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stale_socket_is_replaced_a_live_one_or_a_plain_file_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("robot.sock");
        clear_stale(&path).unwrap();
        let live = UnixListener::bind(&path).unwrap();
        assert!(matches!(clear_stale(&path), Err(ServiceError::AlreadyRunning { .. })));
        // A listener that is gone leaves its file behind: stale, removed.
        drop(live);
        assert!(path.exists());
        clear_stale(&path).unwrap();
        assert!(!path.exists());
        std::fs::write(&path, b"not a socket").unwrap();
        assert!(matches!(clear_stale(&path), Err(ServiceError::SocketPathTaken { .. })));
        assert_eq!(std::fs::read(&path).unwrap(), b"not a socket");
    }
}
