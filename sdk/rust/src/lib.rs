//! tactbench planner SDK for Rust: speak the planner protocol of `PLANNERS.md` (JSON
//! lines on stdin/stdout) without depending on tactbench itself.
//!
//! A planner is a function that moves a [`Robot`] until it stands on the goal (the
//! worker then ends the run) or returns [`Outcome::NoPath`]; [`serve`] answers
//! `describe` and runs the function once per episode:
//!
//! ```no_run
//! use tactbench_planner::{serve, Description, Ended, Outcome, Robot};
//!
//! fn first_free(robot: &mut Robot) -> Result<Outcome, Ended> {
//!     while robot.position() != robot.goal() {
//!         let Some((axis, step)) = robot.face_moves().find(|&m| robot.is_free(m)) else {
//!             return Ok(Outcome::NoPath);
//!         };
//!         robot.step(axis, step, None)?;
//!     }
//!     Ok(Outcome::Reached)
//! }
//!
//! let description = Description::new("first-free", "takes the first free face move");
//! serve(&description, first_free).unwrap();
//! ```

use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::io::{BufRead, Read, Write};
use std::os::fd::{AsFd, AsRawFd, OwnedFd};
use std::os::unix::fs::FileTypeExt;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// The protocol version this SDK speaks.
pub const PROTOCOL: u32 = 1;

/// What a planner says about itself in answer to `describe`.
#[derive(Debug, Clone, Serialize)]
pub struct Description {
    pub name: String,
    pub summary: String,
    pub params: Vec<ParamDescription>,
    pub dims: serde_json::Value,
    pub splits_moves: bool,
}

/// One parameter: its key, its values (the default first) and what it means.
#[derive(Debug, Clone, Serialize)]
pub struct ParamDescription {
    pub key: String,
    pub values: Vec<String>,
    pub meaning: String,
}

impl Description {
    /// A planner for any dimension, without parameters, that does not label its moves.
    pub fn new(name: &str, summary: &str) -> Self {
        Description {
            name: name.to_string(),
            summary: summary.to_string(),
            params: Vec::new(),
            dims: serde_json::Value::from("any"),
            splits_moves: false,
        }
    }

    /// Adds a parameter (`values`: the default first).
    pub fn param(mut self, key: &str, values: &[&str], meaning: &str) -> Self {
        self.params.push(ParamDescription {
            key: key.to_string(),
            values: values.iter().map(|v| v.to_string()).collect(),
            meaning: meaning.to_string(),
        });
        self
    }

    /// Declares that the planner labels its moves `line`, `search` or `backtrack`.
    pub fn splitting_moves(mut self) -> Self {
        self.splits_moves = true;
        self
    }
}

/// How a planner's function ends an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The robot stands on the goal (the worker has ended the run already).
    Reached,
    /// The planner believes the goal unreachable.
    NoPath,
}

/// The worker ended the run while the planner was moving: the goal was reached or a
/// limit was hit. A planner passes it on with `?`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ended {
    pub status: String,
}

/// Why serving the protocol stopped.
#[derive(Debug)]
pub enum ServeError {
    Io(std::io::Error),
    /// A line from the worker that is not a protocol message.
    Message(serde_json::Error),
    /// A message that does not fit where it came (e.g. `sensed` before an episode).
    Unexpected(String),
}

impl std::fmt::Display for ServeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ServeError::Io(e) => write!(f, "the pipe to the worker: {e}"),
            ServeError::Message(e) => write!(f, "a line from the worker: {e}"),
            ServeError::Unexpected(what) => write!(f, "unexpected message: {what}"),
        }
    }
}

impl std::error::Error for ServeError {}

impl From<std::io::Error> for ServeError {
    fn from(e: std::io::Error) -> Self {
        ServeError::Io(e)
    }
}

impl From<serde_json::Error> for ServeError {
    fn from(e: serde_json::Error) -> Self {
        ServeError::Message(e)
    }
}

/// A message from the worker.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum FromWorker {
    Describe {},
    Episode(Episode),
    Sensed { position: Vec<i64>, cubes: String },
    End { status: String },
}

/// One run's facts, as the worker sends them.
#[derive(Debug, Clone, Deserialize)]
pub struct Episode {
    pub dim: usize,
    pub sides: Vec<i64>,
    pub boundary: String,
    pub start: Vec<i64>,
    pub goal: Vec<i64>,
    #[serde(default)]
    pub max_moves: Option<u64>,
    #[serde(default)]
    pub params: BTreeMap<String, String>,
    #[serde(default)]
    pub seed: u64,
    /// How long the worker suggests a wait for its next line tries before it sleeps, in
    /// µs (PLANNERS.md, "Cost"); [`serve`] follows it.
    #[serde(default)]
    pub spin_us: u64,
}

/// A message to the worker.
#[derive(Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum ToWorker<'a> {
    Description(&'a Description),
    Move {
        axis: usize,
        step: i8,
        #[serde(skip_serializing_if = "Option::is_none")]
        label: Option<&'a str>,
    },
    NoPath,
}

/// The two pipes to the worker.
struct Channel<R, W> {
    input: R,
    output: W,
    line: String,
}

impl<R: BufRead, W: Write> Channel<R, W> {
    /// The next message, or `None` when the worker closed the pipe.
    fn read(&mut self) -> Result<Option<FromWorker>, ServeError> {
        self.line.clear();
        if self.input.read_line(&mut self.line)? == 0 {
            return Ok(None);
        }
        Ok(Some(serde_json::from_str(&self.line)?))
    }

    fn write(&mut self, message: &ToWorker<'_>) -> Result<(), ServeError> {
        serde_json::to_writer(&mut self.output, message)?;
        self.output.write_all(b"\n")?;
        self.output.flush()?;
        Ok(())
    }
}

/// One run as the planner sees it: the box, the goal, and what the robot senses where
/// it stands.
pub struct Robot<'c> {
    episode: Episode,
    position: Vec<i64>,
    cubes: Vec<u8>,
    /// Where each face move's cube is in `cubes`: index `2 * axis + (step > 0)`.
    face_at: Vec<usize>,
    channel: &'c mut dyn Mover,
}

/// The robot's side of the channel (object-safe, so `Robot` has no type parameters).
trait Mover {
    fn step(&mut self, axis: usize, step: i8, label: Option<&str>) -> Result<Sensing, Halt>;
}

/// What the robot senses after a move: its position and the neighbour string.
type Sensing = (Vec<i64>, String);

/// Why a move did not come back with a sensing.
enum Halt {
    Ended(String),
    Broken(ServeError),
}

impl<R: BufRead, W: Write> Mover for Channel<R, W> {
    fn step(&mut self, axis: usize, step: i8, label: Option<&str>) -> Result<Sensing, Halt> {
        self.write(&ToWorker::Move { axis, step, label })
            .map_err(Halt::Broken)?;
        read_sensing(self)
    }
}

fn read_sensing<R: BufRead, W: Write>(channel: &mut Channel<R, W>) -> Result<Sensing, Halt> {
    match channel.read().map_err(Halt::Broken)? {
        Some(FromWorker::Sensed { position, cubes }) => Ok((position, cubes)),
        Some(FromWorker::End { status }) => Err(Halt::Ended(status)),
        Some(other) => Err(Halt::Broken(ServeError::Unexpected(format!("{other:?}")))),
        None => Err(Halt::Broken(ServeError::Unexpected(
            "the worker closed the pipe during a run".into(),
        ))),
    }
}

/// Index in the sensing string of the face neighbour `2 * axis + (step > 0)`: the
/// offsets of {−1, 0, 1}^n without the zero, in lexicographic order, axis 0 most
/// significant.
fn face_indices(dim: usize) -> Vec<usize> {
    let centre = (3usize.pow(dim as u32) - 1) / 2;
    let mut indices = Vec::with_capacity(2 * dim);
    for axis in 0..dim {
        let weight = 3usize.pow((dim - 1 - axis) as u32);
        for step in [-1i64, 1] {
            let full = (centre as i64 + step * weight as i64) as usize;
            // The zero offset is left out, so offsets after it move down by one.
            indices.push(if full > centre { full - 1 } else { full });
        }
    }
    indices
}

impl Robot<'_> {
    pub fn episode(&self) -> &Episode {
        &self.episode
    }

    pub fn position(&self) -> &[i64] {
        &self.position
    }

    pub fn goal(&self) -> &[i64] {
        &self.episode.goal
    }

    pub fn dim(&self) -> usize {
        self.episode.dim
    }

    /// A parameter's value (defaults filled in by the worker).
    pub fn param(&self, key: &str) -> Option<&str> {
        self.episode.params.get(key).map(String::as_str)
    }

    /// The 2n face moves as (axis, step), in axis order: axis 0 down, axis 0 up, ...
    pub fn face_moves(&self) -> impl Iterator<Item = (usize, i8)> {
        (0..self.episode.dim).flat_map(|axis| [(axis, -1), (axis, 1)])
    }

    /// Whether the face neighbour of `(axis, step)` is free.
    pub fn is_free(&self, (axis, step): (usize, i8)) -> bool {
        self.cubes[self.face_at[2 * axis + usize::from(step > 0)]] == b'0'
    }

    /// The raw sensing: one of `0`, `1`, `x` per neighbour, in the protocol's order.
    pub fn sensed(&self) -> &[u8] {
        &self.cubes
    }

    /// The cube one face move away.
    pub fn neighbour(&self, (axis, step): (usize, i8)) -> Vec<i64> {
        let mut cube = self.position.clone();
        cube[axis] += i64::from(step);
        cube
    }

    /// One face move; returns once the worker sent what the robot senses there, or
    /// `Err(Ended)` when the worker ended the run (goal reached or a limit).
    pub fn step(&mut self, axis: usize, step: i8, label: Option<&str>) -> Result<(), Ended> {
        match self.channel.step(axis, step, label) {
            Ok((position, cubes)) => {
                self.position = position;
                self.cubes = cubes.into_bytes();
                Ok(())
            }
            Err(Halt::Ended(status)) => Err(Ended { status }),
            Err(Halt::Broken(error)) => {
                // The protocol is broken: nothing a planner could do; the worker ends the run.
                eprintln!("tactbench-planner: {error}");
                std::process::exit(3)
            }
        }
    }
}

/// Serves the protocol on stdin/stdout until the worker closes the pipe: answers
/// `describe`, and runs `plan` once per episode.
pub fn serve<F>(description: &Description, plan: F) -> Result<(), ServeError>
where
    F: FnMut(&mut Robot<'_>) -> Result<Outcome, Ended>,
{
    let spin = Rc::new(Cell::new(Duration::ZERO));
    let stdin = std::io::stdin().as_fd().try_clone_to_owned()?;
    let stdout = std::io::stdout();
    let mut channel = Channel {
        input: std::io::BufReader::new(SpinningInput::new(stdin, spin.clone())),
        output: std::io::BufWriter::new(stdout.lock()),
        line: String::new(),
    };
    serve_channel(description, plan, &mut channel, |episode| {
        spin.set(Duration::from_micros(episode.spin_us));
    })
}

/// The worker's pipe, read without sleeping at first: each `read` tries busily for up to
/// the episode's `spin_us` (the worker asks for it only when it has a core to spare for
/// each planner), and only then
/// waits in `poll(2)`. A terminal or a file (a person typing a planner's input) is read
/// plainly: making it non-blocking would change it for everyone who shares it.
struct SpinningInput {
    pipe: std::fs::File,
    spin: Rc<Cell<Duration>>,
    non_blocking: bool,
}

impl SpinningInput {
    fn new(pipe: OwnedFd, spin: Rc<Cell<Duration>>) -> Self {
        let pipe = std::fs::File::from(pipe);
        let is_pipe = pipe.metadata().is_ok_and(|m| m.file_type().is_fifo());
        let non_blocking = is_pipe && set_non_blocking(&pipe);
        SpinningInput {
            pipe,
            spin,
            non_blocking,
        }
    }

    /// Sleeps until the pipe holds something (or is closed).
    fn wait_for_input(&self) {
        let mut poll = libc::pollfd {
            fd: self.pipe.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: `poll` reads and writes exactly the one `pollfd` it is given, which
        // lives on this stack frame; the descriptor is owned by `self`, so it is open.
        unsafe { libc::poll(&mut poll, 1, -1) };
    }
}

/// Sets `O_NONBLOCK` on `file`; whether it worked.
fn set_non_blocking(file: &std::fs::File) -> bool {
    let fd = file.as_raw_fd();
    // SAFETY: `fcntl` with F_GETFL/F_SETFL reads and sets the flags of a descriptor that
    // `file` owns, so it is open; it touches no memory.
    unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        flags >= 0 && libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) == 0
    }
}

impl Read for SpinningInput {
    fn read(&mut self, buffer: &mut [u8]) -> std::io::Result<usize> {
        if !self.non_blocking {
            return self.pipe.read(buffer);
        }
        let start = Instant::now();
        loop {
            match self.pipe.read(buffer) {
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    if start.elapsed() < self.spin.get() {
                        std::thread::yield_now();
                    } else {
                        self.wait_for_input();
                    }
                }
                other => return other,
            }
        }
    }
}

/// [`serve`] on any pair of pipes.
pub fn serve_on<F, R, W>(
    description: &Description,
    plan: F,
    input: R,
    output: W,
) -> Result<(), ServeError>
where
    F: FnMut(&mut Robot<'_>) -> Result<Outcome, Ended>,
    R: BufRead,
    W: Write,
{
    let mut channel = Channel {
        input,
        output,
        line: String::new(),
    };
    serve_channel(description, plan, &mut channel, |_| ())
}

/// Answers `describe`, and runs `plan` once per episode (told to `on_episode` first).
fn serve_channel<F, R, W>(
    description: &Description,
    mut plan: F,
    channel: &mut Channel<R, W>,
    mut on_episode: impl FnMut(&Episode),
) -> Result<(), ServeError>
where
    F: FnMut(&mut Robot<'_>) -> Result<Outcome, Ended>,
    R: BufRead,
    W: Write,
{
    while let Some(message) = channel.read()? {
        match message {
            FromWorker::Describe {} => channel.write(&ToWorker::Description(description))?,
            FromWorker::Episode(episode) => {
                on_episode(&episode);
                run_episode(channel, episode, &mut plan)?
            }
            other => return Err(ServeError::Unexpected(format!("{other:?}"))),
        }
    }
    Ok(())
}

fn run_episode<F, R, W>(
    channel: &mut Channel<R, W>,
    episode: Episode,
    plan: &mut F,
) -> Result<(), ServeError>
where
    F: FnMut(&mut Robot<'_>) -> Result<Outcome, Ended>,
    R: BufRead,
    W: Write,
{
    let (position, cubes) = match read_sensing(channel) {
        Ok((position, cubes)) => (position, cubes),
        Err(Halt::Ended(_)) => return Ok(()),
        Err(Halt::Broken(error)) => return Err(error),
    };
    let face_at = face_indices(episode.dim);
    let mut robot = Robot {
        episode,
        position,
        cubes: cubes.into_bytes(),
        face_at,
        channel,
    };
    match plan(&mut robot) {
        // A planner that returns without reaching the goal gives up.
        Ok(Outcome::NoPath) | Ok(Outcome::Reached) => channel.write(&ToWorker::NoPath),
        Err(Ended { .. }) => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_indices_follow_the_protocols_order() {
        // 2-D: (−1,−1) (−1,0) (−1,1) (0,−1) (0,1) (1,−1) (1,0) (1,1).
        assert_eq!(face_indices(2), vec![1, 6, 3, 4]);
        assert_eq!(face_indices(1), vec![0, 1]);
    }

    /// A real pipe: (read end, write end).
    fn pipe() -> (OwnedFd, std::fs::File) {
        let mut fds = [0; 2];
        // SAFETY: `pipe` writes two descriptors into the array it is given, which are
        // then owned here and nowhere else.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        use std::os::fd::FromRawFd;
        unsafe {
            (
                OwnedFd::from_raw_fd(fds[0]),
                std::fs::File::from_raw_fd(fds[1]),
            )
        }
    }

    #[test]
    fn a_spinning_pipe_reads_every_line_whether_it_comes_at_once_or_late() {
        let (read_end, mut write_end) = pipe();
        let spin = Rc::new(Cell::new(Duration::from_micros(50)));
        let input = SpinningInput::new(read_end, spin.clone());
        assert!(input.non_blocking, "a pipe is read without blocking");
        let writer = std::thread::spawn(move || {
            for i in 0..200 {
                // Some lines come within the spin, some after it (the reader sleeps).
                if i % 50 == 0 {
                    std::thread::sleep(Duration::from_millis(5));
                }
                writeln!(write_end, "line {i}").unwrap();
            }
        });
        let lines: Vec<String> = std::io::BufReader::new(input)
            .lines()
            .map(Result::unwrap)
            .collect();
        writer.join().unwrap();
        let expected: Vec<String> = (0..200).map(|i| format!("line {i}")).collect();
        assert_eq!(lines, expected);
    }

    #[test]
    fn a_file_is_read_plainly_and_left_blocking() {
        let path = std::env::temp_dir().join(format!("sdk-spin-{}", std::process::id()));
        std::fs::write(&path, "one\ntwo\n").unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let input = SpinningInput::new(file.into(), Rc::new(Cell::new(Duration::from_micros(50))));
        assert!(!input.non_blocking);
        let lines: Vec<String> = std::io::BufReader::new(input)
            .lines()
            .map(Result::unwrap)
            .collect();
        assert_eq!(lines, ["one", "two"]);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn serves_a_describe_and_an_episode_that_ends_at_the_goal() {
        let input = concat!(
            "{\"type\":\"describe\",\"protocol\":1}\n",
            "{\"type\":\"episode\",\"dim\":1,\"sides\":[3],\"boundary\":\"walled\",\"start\":[0],\"goal\":[2]}\n",
            "{\"type\":\"sensed\",\"position\":[0],\"cubes\":\"x0\"}\n",
            "{\"type\":\"sensed\",\"position\":[1],\"cubes\":\"00\"}\n",
            "{\"type\":\"end\",\"status\":\"reached\"}\n",
        );
        let mut output = Vec::new();
        let description = Description::new("up", "always up");
        serve_on(
            &description,
            |robot| loop {
                robot.step(0, 1, Some("line"))?;
            },
            input.as_bytes(),
            &mut output,
        )
        .unwrap();
        let lines: Vec<serde_json::Value> = String::from_utf8(output)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert_eq!(lines[0]["type"], "description");
        assert_eq!(lines[0]["name"], "up");
        assert_eq!(lines[1]["type"], "move");
        assert_eq!(lines[1]["step"], 1);
        assert_eq!(lines[2]["label"], "line");
    }
}
