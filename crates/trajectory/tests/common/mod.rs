//! Fixtures shared by the integration tests.

pub mod topp_problems;
