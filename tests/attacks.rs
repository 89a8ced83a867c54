//! A patient attacker who reads the code, end to end on the real binaries: each test
//! reproduces one attack (numbered as in SECURITY.md's "What holds against a patient
//! attacker") from a raw client or worker written from PROTOCOL.md, and shows that what
//! it was after does not happen and the service still serves.

use std::time::{Duration, Instant};
use tactbench_schemas::messages::ErrorCode;
use tactbench_testkit::*;

fn small_sweep(name: &str, planners: &str) -> String {
    format!(
        "name = \"{name}\"\nseed = 1\ntrials = 2\nplanners = [{planners}]\n\n[[grid]]\ndim = 2\n\
         side = 6\ngenerator = \"uniform\"\ndensity = 0.2\n"
    )
}

/// Attack 5. A raw submit naming a built-in planner with a parameter value it does not have
/// was accepted, and honest workers were charged a refusal per lease for ever. It is
/// refused at submit, naming the spec; an external name still waits for its worker.
#[test]
fn a_built_in_planner_spec_with_an_unknown_value_is_refused_at_submit() {
    let dir = TempDir::new("attack-spec");
    let deployment = Deployment::new("attack-spec", dir.join("results"));
    let _service = deployment.service();
    let client = deployment.credentials("tester");
    for (spec, wanted) in [
        (
            "makepath:backtrack=bogus",
            "parameter `backtrack` = `bogus`",
        ),
        ("bug2:colour=red", "unknown parameter `colour`"),
        ("bfs:x", "makes no sense"),
    ] {
        let toml = small_sweep("bogus", &format!("\"bfs\", \"{spec}\""));
        let refused = raw_submit(&deployment, &client, &toml, Vec::new());
        let Some((code, message)) = refused else {
            panic!("{spec} was accepted");
        };
        assert_eq!(code, ErrorCode::Invalid, "{spec}: {message}");
        assert!(
            message.contains("planners") && (message.contains(wanted) || spec == "bfs:x"),
            "{spec}: {message}"
        );
    }
    let external = small_sweep("external", "\"bfs\", \"tdfs:depth=3\"");
    assert_eq!(
        raw_submit(&deployment, &client, &external, Vec::new()),
        None
    );
    let status = deployment.status(Some("external")).expect("status answers");
    assert_eq!(
        status[0]["waiting_for_planners"],
        serde_json::json!(["tdfs"])
    );
    assert!(deployment
        .status(Some("bogus"))
        .is_none_or(|s| s.is_empty()));
}

/// Attack 7. A 48 MB sweep naming 8,000,000 planners was accepted and stalled the
/// coordinator. Every list of a sweep and its text are bounded, and a submit at each
/// bound's edge is refused at once, naming the field.
#[test]
fn sweeps_past_any_list_bound_are_refused_at_once_naming_the_field() {
    let dir = TempDir::new("attack-lists");
    let deployment = Deployment::new("attack-lists", dir.join("results"));
    let _service = deployment.service();
    let client = deployment.credentials("tester");
    let many = |n: usize, what: &str| vec![what; n].join(", ");
    let planners = small_sweep("many-planners", &many(65, "\"bfs\""));
    let values = (0..1025)
        .map(|v| (v % 50 + 2).to_string())
        .collect::<Vec<_>>();
    let axis = small_sweep("long-axis", "\"bfs\"")
        .replace("side = 6", &format!("side = [{}]", values.join(", ")));
    let grids = format!(
        "{}{}",
        small_sweep("many-grids", "\"bfs\""),
        "[[grid]]\ndim = 2\nside = 4\n".repeat(256)
    );
    let long = format!(
        "{}# {}\n",
        small_sweep("long-text", "\"bfs\""),
        "x".repeat(300 << 10)
    );
    for (toml, field) in [
        (&planners, "planners"),
        (&axis, "grid[0].side"),
        (&grids, "grid"),
        (&long, "text"),
    ] {
        let started = Instant::now();
        let refused = raw_submit(&deployment, &client, toml, Vec::new());
        let Some((code, message)) = refused else {
            panic!("a sweep past the {field} bound was accepted");
        };
        assert_eq!(code, ErrorCode::Invalid, "{message}");
        assert!(
            message.contains(field) && message.contains("more than the limit"),
            "{field}: {message}"
        );
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "the refusal took {:?}",
            started.elapsed()
        );
    }
    let at_the_bounds = small_sweep("at-the-bounds", &many(64, "\"bfs\""));
    assert_eq!(
        raw_submit(&deployment, &client, &at_the_bounds, Vec::new()),
        None
    );
}
