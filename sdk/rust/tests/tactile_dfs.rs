//! The compiled example as a process, spoken to over its pipes as a worker would: it
//! describes itself under the name it is given, walks a corridor to the goal, backs out
//! of a dead end, and gives up when it is walled in.

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

/// Sends `lines` to a fresh `tactile-dfs NAME` and returns every line it answered.
fn converse(lines: &[&str]) -> Vec<serde_json::Value> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactile-dfs"))
        .arg("mine")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the example starts");
    let mut stdin = child.stdin.take().unwrap();
    for line in lines {
        writeln!(stdin, "{line}").unwrap();
    }
    drop(stdin);
    let answers = BufReader::new(child.stdout.take().unwrap())
        .lines()
        .map(|l| serde_json::from_str(&l.unwrap()).unwrap())
        .collect();
    assert!(child.wait().unwrap().success());
    answers
}

#[test]
fn describes_itself_under_its_registered_name() {
    let answers = converse(&[r#"{"type":"describe","protocol":1}"#]);
    assert_eq!(answers.len(), 1);
    assert_eq!(answers[0]["type"], "description");
    assert_eq!(answers[0]["name"], "mine");
    assert_eq!(answers[0]["splits_moves"], true);
    assert_eq!(answers[0]["params"][0]["values"][0], "forward");
}

/// 2-D, 3×2 walled, start (0,0), goal (2,0): (1,0) is blocked, so the way is up and
/// round; the walls around the box read `1`. Sensing order: (−1,−1) (−1,0) (−1,1) (0,−1) (0,1) (1,−1) (1,0) (1,1).
#[test]
fn goes_round_a_blocked_cube_and_ends_when_the_worker_says_reached() {
    let answers = converse(&[
        r#"{"type":"episode","dim":2,"sides":[3,2],"boundary":"walled","start":[0,0],"goal":[2,0]}"#,
        r#"{"type":"sensed","position":[0,0],"cubes":"11110110"}"#,
        r#"{"type":"sensed","position":[0,1],"cubes":"11101101"}"#,
        r#"{"type":"sensed","position":[1,1],"cubes":"00110001"}"#,
        r#"{"type":"sensed","position":[2,1],"cubes":"10101111"}"#,
        r#"{"type":"end","status":"reached"}"#,
    ]);
    let moves: Vec<(u64, i64)> = answers
        .iter()
        .map(|a| (a["axis"].as_u64().unwrap(), a["step"].as_i64().unwrap()))
        .collect();
    assert_eq!(moves, vec![(1, 1), (0, 1), (0, 1), (1, -1)]);
}

#[test]
fn gives_up_when_walled_in() {
    let answers = converse(&[
        r#"{"type":"episode","dim":1,"sides":[3],"boundary":"walled","start":[0],"goal":[2]}"#,
        r#"{"type":"sensed","position":[0],"cubes":"11"}"#,
    ]);
    assert_eq!(answers.len(), 1);
    assert_eq!(answers[0]["type"], "no_path");
}
