//! The integration tests of the application in one test binary (one link, not one per file), a
//! module per family: `cargo test -p kinesight --test kinesight MODULE::` runs one.

mod cli;
mod identify;
