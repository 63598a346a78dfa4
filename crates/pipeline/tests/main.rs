//! The integration tests of `kinesight-pipeline` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-pipeline --test pipeline MODULE::` runs one.

mod pipeline;
