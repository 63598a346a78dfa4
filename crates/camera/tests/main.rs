//! The integration tests of `kinesight-camera` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-camera --test camera MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

mod files;
mod no_alloc;
mod opencv_reference;
mod projection;
