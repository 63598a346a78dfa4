//! The integration tests of `kinesight-robot` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-robot --test robot MODULE::` runs one.

/// Counts allocations per thread for the no-allocation tests (the other tests are unaffected).
#[global_allocator]
static GLOBAL: kinesight_testkit::CountingAllocator = kinesight_testkit::CountingAllocator;

mod description;
mod dexterity;
mod dynamics;
mod inverse_geometry;
mod inverse_kinematics;
mod kinematics;
mod no_alloc;
