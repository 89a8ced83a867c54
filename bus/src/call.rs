//! One request, one reply: a `get` on a coordinator queryable with a JSON payload.

use std::time::{Duration, Instant};
use tactbench_schemas::messages::ErrorReply;
use zenoh::bytes::ZBytes;
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::Session;

/// Why a call got no usable reply.
#[derive(Debug, thiserror::Error)]
pub enum CallError {
    /// Nothing answers on the key (coordinator not reachable yet, or gone).
    #[error("no coordinator answers (is tactbench-service running and reachable?)")]
    NoResponder,
    /// The reply did not come in time.
    #[error("the coordinator did not answer in time")]
    Timeout,
    /// The coordinator answered with an error.
    #[error(transparent)]
    Remote(ErrorReply),
    /// Anything else (session closed, bad reply).
    #[error("{0}")]
    Other(String),
}

/// Sends `payload` to `key` and returns the first reply's payload.
pub(crate) async fn request(
    session: &Session,
    key: &str,
    payload: ZBytes,
    timeout: Duration,
) -> Result<Vec<u8>, CallError> {
    let started = Instant::now();
    let replies = session
        .get(key)
        .payload(payload)
        .target(QueryTarget::BestMatching)
        .consolidation(ConsolidationMode::None)
        .timeout(timeout)
        .await
        .map_err(|e| CallError::Other(e.to_string()))?;
    let Ok(reply) = replies.recv_async().await else {
        return Err(CallError::NoResponder);
    };
    match reply.result() {
        Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
        Err(error) => {
            let bytes = error.payload().to_bytes();
            match serde_json::from_slice::<ErrorReply>(&bytes) {
                Ok(remote) => Err(CallError::Remote(remote)),
                // Zenoh's own error replies are plain text; the one it sends when the
                // query's timeout runs out comes when the timeout has run out.
                Err(_) if started.elapsed() >= timeout => Err(CallError::Timeout),
                Err(_) => Err(CallError::Other(
                    String::from_utf8_lossy(&bytes).into_owned(),
                )),
            }
        }
    }
}
