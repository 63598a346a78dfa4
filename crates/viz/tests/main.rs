//! The integration tests of `kinesight-viz` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-viz --test viz MODULE::` runs one.

mod geometry;
mod recording;
