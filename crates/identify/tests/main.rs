//! The integration tests of `kinesight-identify` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-identify --test identify MODULE::` runs one.

mod base_parameters;
mod calibration;
mod identification;
mod panda;
