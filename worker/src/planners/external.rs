//! Planners outside tactbench: any program that speaks the planner protocol of
//! `PLANNERS.md` (JSON lines on its stdin and stdout), registered on the machine that
//! runs it (`--planner-cmd NAME=COMMAND`), never named by a command in a sweep.
//!
//! The program is held to tactile knowledge by construction: it gets the box, the start
//! and goal, and after every move only what [`Robot::sense`] reports; it moves the robot
//! through [`Robot::step_to`], which refuses what it refuses a built-in planner. One
//! process per worker thread and planner, kept for many runs; a process that crashes,
//! hangs or prints garbage ends that run as `error` (with the tail of its stderr), is
//! killed, and is started again for the next run.

use super::{Description, Dims, Finish, Knowledge, Param, Planner, RunContext};
use crate::rng;
use crate::robot::{Halt, Phase, Robot};
use serde_json::{json, Value};
use std::collections::{HashMap, VecDeque};
use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::process::CommandExt;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, OnceLock, RwLock};
use std::time::Duration;
use tactbench_schemas::PlannerSpec;

/// The planner protocol's version (`PLANNERS.md`).
pub const PROTOCOL: u64 = 1;

/// The longest a planner may take to answer one message.
const PER_MESSAGE: Duration = Duration::from_secs(10);

/// How long a planner may take to describe itself when it is registered.
const DESCRIBE_WITHIN: Duration = Duration::from_secs(20);

/// Bytes of a planner's stderr kept for error messages.
const STDERR_TAIL: usize = 600;

/// The longest line a planner may print.
const MAX_LINE: usize = 64 << 10;

/// A planner registered with `--planner-cmd`.
#[derive(Debug)]
pub struct Registered {
    pub command: String,
    pub description: &'static Description,
    /// The address space the process may take, in MiB.
    pub memory_mib: u64,
}

/// Why a planner could not be registered or run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ExternalError(pub String);

/// The reason a run ran out of time while its program was thinking.
const OUT_OF_TIME: &str = "ran out of time";

impl ExternalError {
    fn out_of_time() -> Self {
        ExternalError(OUT_OF_TIME.into())
    }
}

fn registry() -> &'static RwLock<HashMap<String, Arc<Registered>>> {
    static REGISTRY: OnceLock<RwLock<HashMap<String, Arc<Registered>>>> = OnceLock::new();
    REGISTRY.get_or_init(Default::default)
}

/// The external planner registered under `name`, if any.
pub fn registered(name: &str) -> Option<Arc<Registered>> {
    registry().read().ok()?.get(name).cloned()
}

/// The names of every registered external planner, sorted.
pub fn names() -> Vec<String> {
    let mut names: Vec<String> = registry()
        .read()
        .map(|r| r.keys().cloned().collect())
        .unwrap_or_default();
    names.sort();
    names
}

/// Registers `NAME=COMMAND`: starts the command once, asks it to describe itself, and
/// checks that it calls itself `NAME` and that `NAME` is no built-in planner.
pub fn register(flag: &str, memory_mib: u64) -> Result<&'static Description, ExternalError> {
    let refuse = |reason: String| ExternalError(format!("--planner-cmd {flag:?}: {reason}"));
    let (name, command) = flag
        .split_once('=')
        .map(|(n, c)| (n.trim(), c.trim()))
        .filter(|(n, c)| !n.is_empty() && !c.is_empty())
        .ok_or_else(|| refuse("expected NAME=COMMAND".into()))?;
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "-_".contains(c))
    {
        return Err(refuse("NAME: letters, digits, '-' and '_' only".into()));
    }
    if super::CATALOGUE.iter().any(|e| e.description.name == name) {
        return Err(refuse(format!("{name} is a built-in planner")));
    }
    let mut process = Process::start(command, memory_mib).map_err(|e| refuse(e.0))?;
    let description = process
        .describe()
        .map_err(|e| refuse(format!("{}{}", e.0, process.stderr_tail())))?;
    if description.name != name {
        return Err(refuse(format!(
            "the program calls itself {:?}, not {name:?}",
            description.name
        )));
    }
    let entry = Arc::new(Registered {
        command: command.to_string(),
        description,
        memory_mib,
    });
    registry()
        .write()
        .map_err(|_| refuse("the registry is unusable".into()))?
        .insert(name.to_string(), entry);
    Ok(description)
}

/// A `describe` reply as a [`Description`] (leaked: one per registered planner).
fn description_of(reply: &Value) -> Result<&'static Description, ExternalError> {
    let bad = |what: &str| ExternalError(format!("its description: {what}"));
    if reply["type"] != "description" {
        return Err(bad("expected {\"type\": \"description\", ...}"));
    }
    let leak = |s: &str| -> &'static str { Box::leak(s.to_string().into_boxed_str()) };
    let name = reply["name"].as_str().ok_or_else(|| bad("no name"))?;
    let mut params = Vec::new();
    for param in reply["params"].as_array().cloned().unwrap_or_default() {
        let key = param["key"]
            .as_str()
            .ok_or_else(|| bad("a parameter without key"))?;
        let values: Vec<&'static str> = (param["values"].as_array())
            .ok_or_else(|| bad("a parameter without values"))?
            .iter()
            .filter_map(|v| v.as_str().map(leak))
            .collect();
        if values.is_empty() {
            return Err(bad("a parameter without values"));
        }
        params.push(Param {
            key: leak(key),
            values: Box::leak(values.into_boxed_slice()),
            meaning: leak(param["meaning"].as_str().unwrap_or("")),
        });
    }
    let dims = match &reply["dims"] {
        Value::Object(only) => Dims::Only(
            only.get("only")
                .and_then(Value::as_u64)
                .ok_or_else(|| bad("dims.only"))? as usize,
            leak(only.get("why").and_then(Value::as_str).unwrap_or("")),
        ),
        _ => Dims::Any,
    };
    Ok(Box::leak(Box::new(Description {
        name: leak(name),
        summary: leak(reply["summary"].as_str().unwrap_or("")),
        params: Box::leak(params.into_boxed_slice()),
        knowledge: Knowledge::Tactile,
        dims,
        splits_moves: reply["splits_moves"].as_bool().unwrap_or(false),
    })))
}

/// A running planner program: its stdin, its stdout lines (read by a thread, so a silent
/// program never blocks the worker), and the tail of its stderr.
struct Process {
    child: Child,
    input: ChildStdin,
    lines: Receiver<Result<String, ExternalError>>,
    stderr: Arc<Mutex<VecDeque<u8>>>,
}

impl Process {
    fn start(command: &str, memory_mib: u64) -> Result<Process, ExternalError> {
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
        let (send, lines) = mpsc::channel();
        std::thread::spawn(move || read_lines(BufReader::new(output), send));
        let stderr = Arc::new(Mutex::new(VecDeque::new()));
        let tail = stderr.clone();
        std::thread::spawn(move || keep_tail(errors, &tail));
        Ok(Process {
            child,
            input,
            lines,
            stderr,
        })
    }

    fn send(&mut self, message: &Value) -> Result<(), ExternalError> {
        let mut line = message.to_string();
        line.push('\n');
        (self
            .input
            .write_all(line.as_bytes())
            .and_then(|()| self.input.flush()))
        .map_err(|e| ExternalError(format!("cannot write to it ({e}): it has exited")))
    }

    /// The next line, waiting at most `within`, and noticing at once when the program
    /// has exited (even if something it forked still holds its output open).
    fn receive(&mut self, within: Duration) -> Result<Value, ExternalError> {
        let deadline = std::time::Instant::now() + within;
        loop {
            let slice = deadline
                .saturating_duration_since(std::time::Instant::now())
                .min(Duration::from_millis(20));
            match self.lines.recv_timeout(slice) {
                Err(RecvTimeoutError::Timeout) if std::time::Instant::now() < deadline => {
                    if let Ok(Some(status)) = self.child.try_wait() {
                        return Err(ExternalError(format!("it has exited ({status})")));
                    }
                }
                other => return self.parse(other, within),
            }
        }
    }

    fn parse(
        &mut self,
        line: Result<Result<String, ExternalError>, RecvTimeoutError>,
        within: Duration,
    ) -> Result<Value, ExternalError> {
        match line {
            Ok(Ok(line)) => serde_json::from_str(&line).map_err(|_| {
                let shown: String = line.chars().take(80).collect();
                ExternalError(format!("printed a line that is not JSON: {shown:?}"))
            }),
            Ok(Err(reason)) => Err(reason),
            Err(RecvTimeoutError::Timeout) => Err(ExternalError(format!(
                "gave no answer within {:.1} s",
                within.as_secs_f64()
            ))),
            Err(RecvTimeoutError::Disconnected) => Err(ExternalError("it has exited".into())),
        }
    }

    fn describe(&mut self) -> Result<&'static Description, ExternalError> {
        self.send(&json!({"type": "describe", "protocol": PROTOCOL}))?;
        description_of(&self.receive(DESCRIBE_WITHIN)?)
    }

    fn stderr_tail(&self) -> String {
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

fn read_lines(mut output: impl BufRead, send: mpsc::Sender<Result<String, ExternalError>>) {
    loop {
        let mut line = Vec::new();
        let read = (&mut output)
            .take(MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut line);
        let message = match read {
            Ok(0) => return,
            Ok(_) if line.len() > MAX_LINE => Err(ExternalError(format!(
                "printed a line of more than {MAX_LINE} bytes"
            ))),
            Ok(_) => String::from_utf8(line)
                .map_err(|_| ExternalError("printed a line that is not UTF-8".into())),
            Err(e) => Err(ExternalError(format!("cannot read its output: {e}"))),
        };
        let failed = message.is_err();
        if send.send(message).is_err() || failed {
            return;
        }
    }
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

thread_local! {
    /// This thread's running planner programs, by name.
    static PROCESSES: std::cell::RefCell<HashMap<String, Process>> = Default::default();
}

/// An external planner with the parameters a sweep gives it.
pub struct External {
    entry: Arc<Registered>,
    spec: String,
    params: Vec<(String, String)>,
}

impl External {
    /// Built by the registry once the spec's keys and values are checked.
    pub(crate) fn new(entry: Arc<Registered>, spec: &PlannerSpec) -> Self {
        let description = entry.description;
        let params: Vec<(String, String)> = description
            .params
            .iter()
            .map(|p| {
                (
                    p.key.to_string(),
                    description.param_or_default(spec, p.key).to_string(),
                )
            })
            .collect();
        let given: Vec<(&str, &str)> = spec
            .params
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        External {
            spec: super::registry::canonical(description, &given),
            entry,
            params,
        }
    }

    fn episode(&self, run: &mut RunContext<'_, '_>) -> Value {
        let robot = &run.robot;
        let frame = robot.frame();
        let coords = |i: usize| frame.coords(i);
        let params: serde_json::Map<String, Value> = self
            .params
            .iter()
            .map(|(k, v)| (k.clone(), json!(v)))
            .collect();
        json!({
            "type": "episode",
            "dim": frame.dim(),
            "sides": frame.sides(),
            "boundary": if robot.outside_is_blocked() { "walled" } else { "open" },
            "start": coords(robot.start()),
            "goal": coords(robot.goal()),
            "max_moves": robot.limits().max_moves,
            "max_seconds": robot.limits().max_seconds,
            "params": params,
            "seed": rng::below(&mut run.rng, u64::MAX),
        })
    }

    /// One run in `process`; an error names what the program did wrong.
    fn drive(
        &self,
        process: &mut Process,
        run: &mut RunContext<'_, '_>,
    ) -> Result<Result<Finish, Halt>, ExternalError> {
        process.send(&self.episode(run))?;
        loop {
            if run.robot.position() == run.robot.goal() {
                // The robot senses where it arrives, as every built-in planner's does.
                run.robot.sense();
                process.send(&json!({"type": "end", "status": "reached"}))?;
                return Ok(Ok(Finish::Reached));
            }
            process.send(&sensed(run.robot))?;
            let left = run.robot.time_left().min(PER_MESSAGE);
            let reply = match process.receive(left) {
                // Out of time while the program thinks: the run ends at its time limit,
                // and the program (which may still answer) is not used again.
                Err(_) if run.robot.check_clock().is_err() => {
                    return Err(ExternalError::out_of_time());
                }
                other => other?,
            };
            match reply["type"].as_str() {
                Some("no_path") => return Ok(Ok(Finish::NoPath)),
                Some("move") => {
                    let target = face_target(run.robot, &reply)?;
                    let phase = if reply["label"] == "line" {
                        Phase::Line
                    } else {
                        Phase::Surface
                    };
                    let stepped = run
                        .robot
                        .step_to(target, phase)
                        .and_then(|()| run.robot.check_clock());
                    if let Err(halt) = stepped {
                        if let Some(status) = limit_status(&halt) {
                            let _ = process.send(&json!({"type": "end", "status": status}));
                        }
                        return Ok(Err(halt));
                    }
                }
                _ => {
                    let shown: String = reply.to_string().chars().take(80).collect();
                    return Err(ExternalError(format!(
                        "answered {shown}, not a move or no_path"
                    )));
                }
            }
        }
    }
}

fn limit_status(halt: &Halt) -> Option<&'static str> {
    match halt {
        Halt::StepLimit => Some("step_limit"),
        Halt::TimeLimit => Some("time_limit"),
        Halt::Bug(_) => None,
    }
}

/// The frame index a `move` names, or what is wrong with it.
fn face_target(robot: &Robot<'_>, reply: &Value) -> Result<usize, ExternalError> {
    let frame = robot.frame();
    let axis = reply["axis"]
        .as_u64()
        .filter(|&a| (a as usize) < frame.dim());
    let step = reply["step"].as_i64().filter(|s| s.abs() == 1);
    let (Some(axis), Some(step)) = (axis, step) else {
        return Err(ExternalError(format!(
            "a move needs axis 0..{} and step ±1: {reply}",
            frame.dim()
        )));
    };
    let mut coords = frame.coords(robot.position());
    coords[axis as usize] += step;
    frame
        .index(&coords)
        .ok_or_else(|| ExternalError(format!("moved out of the world to {coords:?}")))
}

/// What the robot senses, as the protocol's `sensed` message: one character per offset
/// in lexicographic order (axis 0 most significant).
fn sensed(robot: &mut Robot<'_>) -> Value {
    let frame = robot.frame();
    let position = frame.coords(robot.position());
    let blocked: HashMap<usize, bool> =
        robot.sense().iter().map(|s| (s.index, s.blocked)).collect();
    let dim = position.len();
    let mut cubes = String::with_capacity(3usize.pow(dim as u32));
    for code in 0..3usize.pow(dim as u32) {
        let mut rest = code;
        let mut offset = vec![0i64; dim];
        for axis in (0..dim).rev() {
            offset[axis] = (rest % 3) as i64 - 1;
            rest /= 3;
        }
        if offset.iter().all(|&o| o == 0) {
            continue;
        }
        let target: Vec<i64> = position.iter().zip(&offset).map(|(p, o)| p + o).collect();
        let state = frame.index(&target).and_then(|i| blocked.get(&i));
        cubes.push(match state {
            Some(true) => '1',
            Some(false) => '0',
            None => 'x',
        });
    }
    json!({"type": "sensed", "position": position, "cubes": cubes})
}

impl Planner for External {
    fn describe(&self) -> &'static Description {
        self.entry.description
    }

    fn spec(&self) -> String {
        self.spec.clone()
    }

    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt> {
        let name = self.entry.description.name;
        let mut process = PROCESSES
            .with(|p| p.borrow_mut().remove(name))
            .map_or_else(
                || Process::start(&self.entry.command, self.entry.memory_mib),
                Ok,
            )
            .map_err(|e| Halt::Bug(format!("planner {name}: {}", e.0)))?;
        match self.drive(&mut process, run) {
            Ok(outcome) => {
                PROCESSES.with(|p| p.borrow_mut().insert(name.to_string(), process));
                outcome
            }
            // The process is dropped (killed); the next run starts it again.
            Err(e) if e.0 == OUT_OF_TIME => Err(Halt::TimeLimit),
            Err(e) => Err(Halt::Bug(format!(
                "planner {name}: {}{}",
                e.0,
                process.stderr_tail()
            ))),
        }
    }
}
