//! One request, one reply: a `get` on a coordinator queryable with a JSON payload.

use std::time::Duration;
use tactbench_schemas::messages::ErrorReply;
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::Session;

/// Why a call got no usable reply.
#[derive(Debug)]
pub enum CallError {
    /// Nothing answers on the key (coordinator not reachable yet, or gone).
    NoResponder,
    /// The reply did not come in time.
    Timeout,
    /// The coordinator answered with an error.
    Remote(ErrorReply),
    /// Anything else (session closed, bad reply).
    Other(String),
}

impl std::fmt::Display for CallError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CallError::NoResponder => write!(
                f,
                "no coordinator answers (is tactbench-service running and reachable?)"
            ),
            CallError::Timeout => write!(f, "the coordinator did not answer in time"),
            CallError::Remote(e) => write!(f, "{} ({})", e.message, e.code),
            CallError::Other(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for CallError {}

/// Sends `payload` to `key` and returns the first reply's payload.
pub(crate) async fn request(
    session: &Session,
    key: &str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<Vec<u8>, CallError> {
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
                Err(_) => {
                    let text = String::from_utf8_lossy(&bytes).into_owned();
                    if text.contains("Timeout") {
                        Err(CallError::Timeout)
                    } else {
                        Err(CallError::Other(text))
                    }
                }
            }
        }
    }
}
