//! One running planner program (`PLANNERS.md`): started under `sh -c` with an
//! address-space limit, in its own process group, with a cleared environment; lines
//! written to its stdin; lines read from its stdout by the run's own thread, waiting with
//! `poll(2)` so that a silent program never blocks the worker and a move costs no thread
//! hand-over; the tail of its stderr kept for error messages.

use super::external::ExternalError;
use serde_json::Value;
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::os::fd::{AsFd, AsRawFd, BorrowedFd};
use std::os::unix::process::CommandExt;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Bytes of a planner's stderr kept for error messages.
const STDERR_TAIL: usize = 600;

/// The longest line a planner may print.
pub(crate) const MAX_LINE: usize = 64 << 10;

/// How often a wait for a line looks whether the program has exited (a forked child may
/// hold its stdout open after it died).
const EXIT_CHECK: Duration = Duration::from_millis(20);

/// A running planner program.
pub(crate) struct Process {
    child: Child,
    input: ChildStdin,
    output: ChildStdout,
    /// Bytes read from stdout that do not end a line yet (and whole lines not yet asked for).
    pending: Vec<u8>,
    stderr: Arc<Mutex<VecDeque<u8>>>,
}

impl Process {
    pub(crate) fn start(command: &str, memory_mib: u64) -> Result<Process, ExternalError> {
        let limited = format!(
            "ulimit -v {} 2>/dev/null; exec {command}",
            memory_mib * 1024
        );
        let mut child = Command::new("sh")
            .args(["-c", &limited])
            // Its own process group, so that whatever it forks dies with it.
            .process_group(0)
            .env_clear()
            .envs(
                ["PATH", "HOME", "LANG"]
                    .iter()
                    .filter_map(|k| Some((k, std::env::var_os(k)?))),
            )
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| ExternalError(format!("cannot start `{command}`: {e}")))?;
        let input = child.stdin.take().expect("piped");
        let output = child.stdout.take().expect("piped");
        let errors = child.stderr.take().expect("piped");
        let stderr = Arc::new(Mutex::new(VecDeque::new()));
        let tail = stderr.clone();
        std::thread::spawn(move || keep_tail(errors, &tail));
        Ok(Process {
            child,
            input,
            output,
            pending: Vec::new(),
            stderr,
        })
    }

    /// Writes one line (`line` without its newline).
    pub(crate) fn send_line(&mut self, line: &str) -> Result<(), ExternalError> {
        let mut bytes = Vec::with_capacity(line.len() + 1);
        bytes.extend_from_slice(line.as_bytes());
        bytes.push(b'\n');
        (self
            .input
            .write_all(&bytes)
            .and_then(|()| self.input.flush()))
        .map_err(|e| ExternalError(format!("cannot write to it ({e}): it has exited")))
    }

    pub(crate) fn send(&mut self, message: &Value) -> Result<(), ExternalError> {
        self.send_line(&message.to_string())
    }

    /// The next line as JSON, waiting at most `within`, and noticing within
    /// [`EXIT_CHECK`] when the program has exited.
    pub(crate) fn receive(&mut self, within: Duration) -> Result<Value, ExternalError> {
        let line = self.next_line(within)?;
        serde_json::from_str(&line).map_err(|_| {
            let shown: String = line.chars().take(80).collect();
            ExternalError(format!("printed a line that is not JSON: {shown:?}"))
        })
    }

    fn next_line(&mut self, within: Duration) -> Result<String, ExternalError> {
        let deadline = Instant::now() + within;
        loop {
            if let Some(end) = self.pending.iter().position(|&b| b == b'\n') {
                if end > MAX_LINE {
                    return Err(ExternalError(format!(
                        "printed a line of more than {MAX_LINE} bytes"
                    )));
                }
                let line: Vec<u8> = self.pending.drain(..=end).collect();
                return String::from_utf8(line)
                    .map(|l| l.trim_end_matches('\n').to_string())
                    .map_err(|_| ExternalError("printed a line that is not UTF-8".into()));
            }
            if self.pending.len() > MAX_LINE {
                return Err(ExternalError(format!(
                    "printed a line of more than {MAX_LINE} bytes"
                )));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(ExternalError(format!(
                    "gave no answer within {:.1} s",
                    within.as_secs_f64()
                )));
            }
            if wait_readable(self.output.as_fd(), left.min(EXIT_CHECK))? {
                self.read_available()?;
            } else if let Ok(Some(status)) = self.child.try_wait() {
                return Err(ExternalError(format!("it has exited ({status})")));
            }
        }
    }

    /// One `read` of what the pipe holds (it does not block: the pipe is readable).
    fn read_available(&mut self) -> Result<(), ExternalError> {
        let mut buffer = [0u8; 16 << 10];
        match self.output.read(&mut buffer) {
            Ok(0) => Err(ExternalError("it has exited".into())),
            Ok(n) => {
                self.pending.extend_from_slice(&buffer[..n]);
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(()),
            Err(e) => Err(ExternalError(format!("cannot read its output: {e}"))),
        }
    }

    pub(crate) fn stderr_tail(&self) -> String {
        // Give the stderr thread a moment to read what a dying program printed last.
        std::thread::sleep(Duration::from_millis(20));
        let tail = self
            .stderr
            .lock()
            .map(|t| t.iter().copied().collect::<Vec<u8>>())
            .unwrap_or_default();
        let text = String::from_utf8_lossy(&tail);
        let text = text.trim();
        if text.is_empty() {
            String::new()
        } else {
            let printable: String = text
                .chars()
                .map(|c| if c.is_control() { ' ' } else { c })
                .collect();
            format!("; its stderr ends: {printable}")
        }
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        // The whole process group: the program and anything it forked.
        let group = format!("-{}", self.child.id());
        let _ = Command::new("kill").args(["-KILL", "--", &group]).status();
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Whether `fd` has something to read (data, or its end) within `timeout`.
fn wait_readable(fd: BorrowedFd<'_>, timeout: Duration) -> Result<bool, ExternalError> {
    let mut poll = libc::pollfd {
        fd: fd.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    let millis = timeout.as_millis().clamp(1, i32::MAX as u128) as libc::c_int;
    // SAFETY: `poll` reads and writes exactly the one `pollfd` it is given, which lives
    // on this stack frame for the call; the descriptor is borrowed, so it stays open.
    let ready = unsafe { libc::poll(&mut poll, 1, millis) };
    if ready < 0 {
        let error = std::io::Error::last_os_error();
        if error.kind() == std::io::ErrorKind::Interrupted {
            return Ok(false);
        }
        return Err(ExternalError(format!(
            "cannot wait for its output: {error}"
        )));
    }
    Ok(ready > 0)
}

fn keep_tail(mut errors: impl Read, tail: &Mutex<VecDeque<u8>>) {
    let mut buffer = [0u8; 4096];
    while let Ok(n) = errors.read(&mut buffer) {
        if n == 0 {
            return;
        }
        if let Ok(mut tail) = tail.lock() {
            tail.extend(&buffer[..n]);
            while tail.len() > STDERR_TAIL {
                tail.pop_front();
            }
        }
    }
}
