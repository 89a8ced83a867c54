//! The planning library's integration suites, one module per file of this folder, built
//! as one test binary: one link instead of seven, and libtest runs the suites side by
//! side. Run one suite with its module as the filter: `cargo test -p tactbench-worker
//! --test planning oracle::`.

mod bound_fixtures;
mod bug_family;
mod common;
mod determinism;
mod known_answers;
mod oracle;
mod real_maps;
mod search_methods;
