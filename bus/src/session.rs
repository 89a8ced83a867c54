//! Session configurations. The coordinator runs a router that workers and the CLI
//! connect to; multicast scouting is off everywhere (explicit endpoints only).

use anyhow::{anyhow, Result};
use zenoh::{Config, Session};

fn base(mode: &str) -> Result<Config> {
    let mut config = Config::default();
    set(&mut config, "mode", &format!("{mode:?}"))?;
    set(&mut config, "scouting/multicast/enabled", "false")?;
    set(&mut config, "scouting/delay", "0")?;
    Ok(config)
}

fn set(config: &mut Config, key: &str, json5: &str) -> Result<()> {
    config
        .insert_json5(key, json5)
        .map_err(|e| anyhow!("zenoh config {key} = {json5}: {e}"))
}

fn endpoints(list: &[String]) -> String {
    serde_json::to_string(list).expect("strings serialise")
}

/// The coordinator's router, listening on the given endpoints.
pub fn router(listen: &[String]) -> Result<Config> {
    let mut config = base("router")?;
    set(
        &mut config,
        "listen/endpoints",
        &endpoints(list_or_error(listen)?),
    )?;
    Ok(config)
}

/// A worker or CLI client. With `wait_for_router` it keeps retrying until the router is
/// up (workers); without, opening fails at once when nothing listens (CLI).
pub fn client(connect: &[String], wait_for_router: bool, lease_ms: u64) -> Result<Config> {
    let mut config = base("client")?;
    set(
        &mut config,
        "connect/endpoints",
        &endpoints(list_or_error(connect)?),
    )?;
    if wait_for_router {
        set(&mut config, "connect/timeout_ms", "-1")?;
        set(&mut config, "connect/exit_on_failure", "false")?;
    }
    set(
        &mut config,
        "transport/link/tx/lease",
        &lease_ms.to_string(),
    )?;
    Ok(config)
}

fn list_or_error(list: &[String]) -> Result<&[String]> {
    if list.is_empty() {
        Err(anyhow!("no endpoint given"))
    } else {
        Ok(list)
    }
}

/// Opens a session (call from a multi-thread tokio runtime).
pub async fn open(config: Config) -> Result<Session> {
    zenoh::open(config).await.map_err(|e| {
        // zenoh appends the source location of the error; users need only the message.
        let text = e.to_string();
        let message = text.split(" at /").next().unwrap_or(&text).trim_end();
        anyhow!(
            "cannot open the zenoh session: {}",
            message.trim_end_matches('!')
        )
    })
}
