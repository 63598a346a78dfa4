//! The integration tests of `kinesight-pipeline` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-pipeline --test pipeline MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

mod calibration;
mod pipeline;
mod press;
mod render_moments;
mod render_tags;
mod replay;
mod scenario;
mod stages;
mod support {
    pub mod toy_stages;
}
