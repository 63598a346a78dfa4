//! The integration tests of `kinesight-trajectory` in one test binary (one link, not one per file),
//! a module per family: `cargo test -p kinesight-trajectory --test trajectory MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

mod common;
mod kinodynamic;
mod no_allocation;
mod otg;
mod ptp;
mod task_space;
mod topp;
mod topp_ra;
