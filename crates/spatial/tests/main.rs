//! The integration tests of `kinesight-spatial` in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight-spatial --test spatial MODULE::` runs one.

mod common;
mod l_omega;
mod se3;
mod so3;
mod transform;
mod trig;
