//! kinesight-stage's integration tests, one binary.

mod tag;
