//! tactbench-bus: everything that touches Zenoh, behind one small crate.
//!
//! - [`keys`]: the key space of `schemas/PROTOCOL.md` under a configurable prefix;
//! - [`session`]: router (coordinator) and client (worker, CLI) session configurations;
//! - [`call`]: one request, one reply, with timeouts and typed errors;
//! - [`worker`]: the worker loop, generic over the function that runs jobs, so this crate
//!   never sees a planner.

pub mod call;
pub mod keys;
pub mod session;
pub mod worker;

pub use keys::Keys;
pub use zenoh;
