//! The integration tests of `kinesight-sim` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-sim --test sim MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

mod contact;
mod layers;
mod plant;
mod render;
