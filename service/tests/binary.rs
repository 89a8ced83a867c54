//! The `tactbench-service` binary refuses bad input with a one-line error and exit 1.

use std::process::Command;

fn service(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tactbench-service"))
        .args(args)
        .output()
        .expect("the service starts")
}

#[test]
fn a_bad_listen_endpoint_is_refused() {
    let dir = std::env::temp_dir().join(format!("tactbench-service-bad-{}", std::process::id()));
    let out = service(&["--listen", "nonsense", "--results", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("nonsense"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_damaged_manifest_is_refused_with_its_path() {
    let dir =
        std::env::temp_dir().join(format!("tactbench-service-manifest-{}", std::process::id()));
    let sweep = dir.join("sweeps").join("broken");
    std::fs::create_dir_all(&sweep).unwrap();
    std::fs::write(sweep.join("manifest.json"), "{ not json").unwrap();
    let out = service(&[
        "--listen",
        "tcp/127.0.0.1:1",
        "--results",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("manifest.json") && err.contains("not a tactbench manifest"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
