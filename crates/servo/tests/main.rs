//! The integration tests of `kinesight-servo` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-servo --test servo MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

mod interaction_fd;
mod laws;
mod modes;
mod no_alloc;
mod scenarios;
mod secondary;
mod singular;
mod tracking;
