//! The integration tests of `kinesight-control` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-control --test control MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

mod common;
mod free_space;
mod impedance;
mod joint;
mod joint_laws;
mod no_alloc;
mod operational;
