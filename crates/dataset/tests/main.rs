//! The integration tests of `kinesight-dataset` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-dataset --test dataset MODULE::` runs one.

// first: its `require_testdata!` is then in scope in every module below
#[macro_use]
mod common;

mod bad_input;
mod real_sequence;
mod record_read;
mod replay;
mod video;
