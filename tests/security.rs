//! End-to-end tests of who may use the bus: users and roles (Zenoh usrpwd + access
//! control), TLS and mutual TLS (certificates made here with the `rcgen` crate: the
//! same kind the README's `openssl` commands make, ECDSA P-256 with the names as SANs), and the refusal to listen openly off loopback. All
//! with the real binaries on loopback.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use tactbench_bus::session::Credentials;
use tactbench_testkit::*;

const E2E: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e.toml");

const USERS: &str = r#"
[[users]]
name = "w1"
role = "worker"
password = "w1-secret"

[[users]]
name = "w2"
role = "worker"
password = "w2-secret"

[[users]]
name = "alice"
role = "client"
password = "alice-secret"

[[users]]
name = "bob"
role = "client"
password = "bob-secret"

[[users]]
name = "ada"
role = "admin"
password = "ada-secret"

[[users]]
name = "rita"
role = "reader"
password = "rita-secret"
"#;

/// `--user NAME --password-file FILE` for a user of [`USERS`] (the file is written in `dir`).
fn login(dir: &TempDir, user: &str) -> Vec<String> {
    let file = dir.join(&format!("{user}.password"));
    std::fs::write(&file, format!("{user}-secret\n")).unwrap();
    vec![
        "--user".into(),
        user.into(),
        "--password-file".into(),
        file.to_string_lossy().into_owned(),
    ]
}

/// A deployment whose service takes the users of [`USERS`]; its own commands log in as
/// `alice` (a client).
fn with_users(dir: &TempDir, tag: &str) -> Deployment {
    let users = dir.join("users.toml");
    std::fs::write(&users, USERS).unwrap();
    let mut deployment = Deployment::new(tag, dir.join("results"));
    deployment.service_flags = vec!["--users".into(), users.to_string_lossy().into_owned()];
    deployment.client_login = login(dir, "alice");
    deployment
}

/// `tactbench ARGS --connect ... --prefix ...` logged in with `flags` instead.
fn client_as(deployment: &Deployment, flags: &[String], args: &[&str]) -> Output {
    let endpoint = deployment.endpoint();
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--connect", &endpoint, "--prefix", &deployment.prefix]);
    all.extend(flags.iter().map(String::as_str));
    tactbench(&all)
}

/// Waits (bounded) for a process to exit; its status and standard error.
fn exit_of(mut process: Process, within: Duration) -> (bool, String) {
    let started = Instant::now();
    while started.elapsed() < within {
        if let Ok(Some(status)) = process.child.try_wait() {
            let mut text = String::new();
            if let Some(mut err) = process.child.stderr.take() {
                use std::io::Read;
                let _ = err.read_to_string(&mut text);
            }
            return (status.success(), text);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("{} did not exit within {within:?}", process.name);
}

#[test]
fn users_and_roles_decide_who_may_do_what_and_a_sweep_still_completes_exactly() {
    let dir = TempDir::new("users");
    let deployment = with_users(&dir, "users");
    let _service = deployment.service();

    // Refused connections: no credentials, a wrong password, an unknown user.
    std::fs::write(dir.join("wrong.password"), "nope\n").unwrap();
    let wrong_password = vec![
        "--user".to_string(),
        "alice".into(),
        "--password-file".into(),
        dir.join("wrong.password").to_string_lossy().into_owned(),
    ];
    let unknown = vec![
        "--user".to_string(),
        "mallory".into(),
        "--password-file".into(),
        dir.join("wrong.password").to_string_lossy().into_owned(),
    ];
    for (what, flags) in [
        ("no credentials", vec![]),
        ("a wrong password", wrong_password),
        ("an unknown user", unknown),
    ] {
        let out = client_as(&deployment, &flags, &["status"]);
        assert!(!out.status.success(), "{what} was let in");
        assert!(
            stderr(&out).contains("refused this session") && out.status.code() == Some(6),
            "{what}: {}",
            stderr(&out)
        );
    }

    // Each role only its part; every denial is a clear error, not a timeout.
    let worker = login(&dir, "w1");
    let reader = login(&dir, "rita");
    assert!(
        deployment.client(&["submit", E2E]).status.success(),
        "alice submits"
    );
    for (who, flags, args) in [
        ("a worker", &worker, vec!["submit", E2E]),
        ("a worker", &worker, vec!["cancel", "e2e"]),
        ("a reader", &reader, vec!["cancel", "e2e"]),
        ("a reader", &reader, vec!["submit", E2E]),
    ] {
        let started = Instant::now();
        let out = client_as(&deployment, flags, &args);
        assert!(!out.status.success(), "{who} could {args:?}");
        assert!(
            stderr(&out).contains("may not do this"),
            "{who}: {}",
            stderr(&out)
        );
        assert!(
            started.elapsed() < Duration::from_secs(8),
            "{who}: a denial took too long"
        );
    }
    // A client cancels only the sweeps it submitted; an admin any. Alice submits a
    // second sweep; bob may not cancel either, ada cancels the second.
    let slow = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/slow.toml");
    assert!(deployment.client(&["submit", slow]).status.success());
    let bob = login(&dir, "bob");
    for sweep in ["e2e", "slow"] {
        let out = client_as(&deployment, &bob, &["cancel", sweep]);
        assert_eq!(
            out.status.code(),
            Some(6),
            "bob cancelled {sweep}: {}",
            stderr(&out)
        );
        assert!(
            stderr(&out).contains("was submitted by \"alice\""),
            "{}",
            stderr(&out)
        );
    }
    assert_eq!(
        deployment.state("e2e"),
        "running",
        "bob's cancel took effect"
    );
    let ada = login(&dir, "ada");
    let out = client_as(&deployment, &ada, &["cancel", "slow"]);
    assert!(out.status.success(), "the admin's cancel: {}", stderr(&out));
    assert_eq!(deployment.state("slow"), "cancelled");
    let manifest =
        std::fs::read_to_string(deployment.results.join("sweeps/e2e/manifest.json")).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    assert_eq!(manifest["submitter"], "alice", "{manifest}");
    for args in [["status"], ["workers"]] {
        assert!(
            client_as(&deployment, &reader, &args).status.success(),
            "a reader reads"
        );
    }
    let reader_login = Credentials {
        user: Some(("rita".into(), "rita-secret".into())),
        ..Default::default()
    };
    assert!(
        !progress_reaches_a_client(&deployment, &reader_login),
        "a reader's publication on the progress key reached a client"
    );
    let client_as_worker = deployment.worker_with("alice", &login(&dir, "alice"), Stdio::piped());
    let (ok, text) = exit_of(client_as_worker, Duration::from_secs(30));
    assert!(
        !ok && text.contains("does not let worker alice pull jobs"),
        "{text}"
    );
    let renamed = deployment.worker_with("w9", &worker, Stdio::piped());
    let (ok, text) = exit_of(renamed, Duration::from_secs(30));
    assert!(
        !ok && text.contains("a worker's name is its user name"),
        "{text}"
    );

    // An authenticated worker that forges results, and one that hands in as another.
    let w2 = Credentials {
        user: Some(("w2".into(), "w2-secret".into())),
        ..Default::default()
    };
    assert_forgeries_refused(&forge_hand_ins(&deployment, "w2", &w2, 3), "w2");
    let status = deployment.status(Some("e2e")).unwrap();
    assert_eq!(status[0]["rejected_hand_ins"]["w2"], 4);
    assert!(
        impersonation_is_denied(&deployment, &w2, "w1"),
        "w2 could pull or hand in on w1's keys"
    );

    let _w1 = deployment.worker_with("w1", &worker, Stdio::null());
    wait_for(Duration::from_secs(120), "e2e completes", || {
        deployment.state("e2e") == "completed"
    });
    assert_exact(&deployment.results, "e2e");
    let runs = read_table(&deployment.results, "runs", "e2e");
    assert!(
        runs.iter().all(|r| r["worker"] == "w1"),
        "a forged row was stored"
    );
}

/// Whether a made-up "completed" progress, published by `publisher`, reaches a client
/// (alice) subscribed to the sweep's progress: it must not, or `submit --wait` would
/// believe it. The coordinator's own progress still arrives meanwhile.
fn progress_reaches_a_client(deployment: &Deployment, publisher: &Credentials) -> bool {
    use tactbench_bus::{session, Keys};
    let alice = Credentials {
        user: Some(("alice".into(), "alice-secret".into())),
        ..Default::default()
    };
    runtime().block_on(async {
        let keys = Keys::new(&deployment.prefix);
        let open = |login: &Credentials| {
            let config = session::client(&[deployment.endpoint()], false, 2000, login).unwrap();
            session::open(config)
        };
        let (listener, liar) = (open(&alice).await.unwrap(), open(publisher).await.unwrap());
        let progress = listener
            .subscribe_latest(&keys.progress("e2e"), 64)
            .await
            .unwrap();
        let fake = br#"{"v":12,"sweep":"e2e","state":"completed","total_jobs":520,"done_jobs":520,"leased_jobs":0,"failed_runs":0,"runs_per_second":0.0,"elapsed_seconds":0.0,"workers":["made-up"]}"#;
        tokio::time::sleep(Duration::from_millis(300)).await;
        let published = liar.publish(&keys.progress("e2e"), fake.to_vec()).await;
        let mut heard_fake = false;
        let mut heard_real = false;
        let until = Instant::now() + Duration::from_secs(3);
        while Instant::now() < until && !(heard_fake && heard_real) {
            let left = until.saturating_duration_since(Instant::now());
            match tokio::time::timeout(left, progress.next()).await {
                Ok(Some(bytes)) if bytes == fake.to_vec() => heard_fake = true,
                Ok(Some(_)) => heard_real = true,
                _ => break,
            }
        }
        assert!(heard_real, "the client hears the coordinator's progress");
        let _ = published;
        listener.close(Duration::from_secs(2)).await;
        liar.close(Duration::from_secs(2)).await;
        heard_fake
    })
}

/// Whether worker `as_user`'s keys give nothing to another worker's session: no reply
/// at all (access control drops the query), for pulling and for handing in.
fn impersonation_is_denied(
    deployment: &Deployment,
    credentials: &Credentials,
    victim: &str,
) -> bool {
    use tactbench_bus::call::CallError;
    use tactbench_bus::{session, Keys};
    let runtime = runtime();
    runtime.block_on(async {
        let config = session::client(&[deployment.endpoint()], false, 2000, credentials).unwrap();
        let peer = session::open(config).await.unwrap();
        let keys = Keys::new(&deployment.prefix);
        let mut denied = true;
        for key in [keys.jobs_next(victim), keys.results_submit(victim)] {
            let reply = peer
                .request(&key, b"{}".to_vec(), Duration::from_secs(5))
                .await;
            denied &= matches!(reply, Err(CallError::NoResponder));
        }
        denied &= peer.coordinator_answers(&keys).await;
        peer.close(Duration::from_secs(2)).await;
        denied
    })
}

/// A certificate authority made for a test: its certificate and key.
struct Authority {
    certificate: rcgen::Certificate,
    key: rcgen::KeyPair,
}

/// Writes `NAME.pem` and `NAME.key` (PKCS #8, as `openssl req -nodes` writes it) in `dir`.
fn write_identity(dir: &Path, name: &str, certificate: &rcgen::Certificate, key: &rcgen::KeyPair) {
    std::fs::write(dir.join(format!("{name}.pem")), certificate.pem()).unwrap();
    std::fs::write(dir.join(format!("{name}.key")), key.serialize_pem()).unwrap();
}

fn named(name: &str) -> rcgen::DistinguishedName {
    let mut subject = rcgen::DistinguishedName::new();
    subject.push(rcgen::DnType::CommonName, name);
    subject
}

/// A CA (`NAME.pem`, `NAME.key`) in `dir`, made with the `rcgen` crate (ECDSA P-256).
fn make_ca(dir: &Path, name: &str) -> Authority {
    let key = rcgen::KeyPair::generate().unwrap();
    let mut params = rcgen::CertificateParams::new(Vec::<String>::new()).unwrap();
    params.distinguished_name = named(name);
    params.is_ca = rcgen::IsCa::Ca(rcgen::BasicConstraints::Unconstrained);
    params.key_usages = vec![
        rcgen::KeyUsagePurpose::KeyCertSign,
        rcgen::KeyUsagePurpose::DigitalSignature,
    ];
    let certificate = params.self_signed(&key).unwrap();
    write_identity(dir, name, &certificate, &key);
    Authority { certificate, key }
}

/// A certificate `NAME.pem` / `NAME.key` signed by `ca`, for the names in `san` (DNS
/// names, or IP addresses), good for servers and clients.
fn make_cert(dir: &Path, name: &str, ca: &Authority, san: &[&str]) {
    let key = rcgen::KeyPair::generate().unwrap();
    let names: Vec<String> = san.iter().map(|s| s.to_string()).collect();
    let mut params = rcgen::CertificateParams::new(names).unwrap();
    params.distinguished_name = named(name);
    params.is_ca = rcgen::IsCa::ExplicitNoCa;
    params.extended_key_usages = vec![
        rcgen::ExtendedKeyUsagePurpose::ServerAuth,
        rcgen::ExtendedKeyUsagePurpose::ClientAuth,
    ];
    let certificate = params.signed_by(&key, &ca.certificate, &ca.key).unwrap();
    write_identity(dir, name, &certificate, &key);
}

fn path_of(dir: &TempDir, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

#[test]
fn tls_refuses_plain_clients_the_wrong_ca_and_with_mutual_tls_clients_without_a_certificate() {
    let dir = TempDir::new("tls");
    let ca = make_ca(&dir.0, "ca");
    make_ca(&dir.0, "other-ca");
    make_cert(&dir.0, "server", &ca, &["localhost", "127.0.0.1"]);
    make_cert(&dir.0, "client", &ca, &["client"]);
    let server_identity = vec![
        "--tls-cert".to_string(),
        path_of(&dir, "server.pem"),
        "--tls-key".into(),
        path_of(&dir, "server.key"),
    ];
    let trust = |ca: &str| vec!["--tls-ca".to_string(), path_of(&dir, ca)];

    let mut deployment = Deployment::new("tls", dir.join("results"));
    deployment.scheme = "tls";
    deployment.service_flags = server_identity.clone();
    deployment.client_login = trust("ca.pem");
    let service = deployment.service();
    assert!(
        deployment.client(&["submit", E2E]).status.success(),
        "a client trusting the CA"
    );
    let wrong_ca = client_as(&deployment, &trust("other-ca.pem"), &["status"]);
    assert!(
        !wrong_ca.status.success(),
        "a client trusting another CA got in"
    );
    let plain = tactbench(&[
        "status",
        "--connect",
        &format!("tcp/127.0.0.1:{}", deployment.port),
        "--prefix",
        &deployment.prefix,
    ]);
    assert!(!plain.status.success(), "a plain tcp/ client got in");
    let _worker = deployment.worker_with("w", &trust("ca.pem"), Stdio::null());
    wait_for(Duration::from_secs(120), "e2e completes over TLS", || {
        deployment.state("e2e") == "completed"
    });
    drop(service);

    let mut mutual = Deployment::new("mtls", dir.join("results-mtls"));
    mutual.scheme = "tls";
    mutual.service_flags = server_identity;
    mutual.service_flags.extend(trust("ca.pem"));
    let mut with_cert = trust("ca.pem");
    with_cert.extend([
        "--tls-cert".into(),
        path_of(&dir, "client.pem"),
        "--tls-key".into(),
        path_of(&dir, "client.key"),
    ]);
    mutual.client_login = with_cert;
    let _mutual_service = mutual.service();
    assert!(
        mutual.client(&["status"]).status.success(),
        "a client with a certificate"
    );
    let without = client_as(&mutual, &trust("ca.pem"), &["status"]);
    assert!(
        !without.status.success(),
        "a client without a certificate got in"
    );
}

#[test]
fn listening_off_loopback_needs_users_or_insecure() {
    let dir = TempDir::new("open");
    let port = free_port().to_string();
    let listen = format!("tcp/0.0.0.0:{port}");
    let service = |extra: &[&str]| {
        Command::new(binary("tactbench-service"))
            .args(["--listen", &listen, "--results", &path_of(&dir, "results")])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let refused = service(&[]).wait_with_output().unwrap();
    assert!(!refused.status.success());
    let text = String::from_utf8_lossy(&refused.stderr);
    assert!(
        text.contains("refusing to listen on") && text.contains("--insecure"),
        "{text}"
    );
    assert_eq!(text.trim().lines().count(), 1, "one line: {text}");
    let _open = Process {
        child: service(&["--insecure"]),
        name: "insecure service".into(),
    };
    wait_for(
        Duration::from_secs(20),
        "the --insecure service answers",
        || {
            tactbench(&["status", "--connect", &format!("tcp/127.0.0.1:{port}")])
                .status
                .success()
        },
    );
}
