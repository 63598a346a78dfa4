//! The integration tests of `kinesight-vision` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-vision --test vision MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

// first: its `require_testdata!` is then in scope in every module below
#[macro_use]
mod common;

#[cfg(feature = "kornia")]
mod apriltag;
#[cfg(feature = "opencv")]
mod calibrate;
mod handeye;
#[cfg(feature = "opencv")]
mod klt;
#[cfg(feature = "opencv")]
mod lines;
mod moments;
#[cfg(feature = "kornia")]
mod pose;
mod tag_layout;
