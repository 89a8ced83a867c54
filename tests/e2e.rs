//! The end-to-end suites, one module per file of this folder, built as one test binary of
//! the client package (so cargo builds the real binaries first). One binary instead of
//! one per file: the suites mostly wait on the processes they start, and in one binary
//! libtest runs the tests of every suite side by side, where cargo ran the binaries one
//! after another; it also links once instead of twelve times. Run one suite with its
//! module as the filter: `cargo test -p tactbench --test e2e sweeps::`.

mod attacks;
mod batch;
mod byo;
mod cli;
mod faults;
mod hostile;
mod hosts;
mod integrity;
mod security;
mod sites;
mod sweeps;
mod tidy;
