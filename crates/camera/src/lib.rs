//! Camera models (Dombre & Khalil ch. 6, [6.12] and [6.17]-[6.18]).
//!
//! Pixel convention, for the whole project: OpenCV's. Pixel centres sit at integer coordinates,
//! `(0, 0)` is the centre of the top-left pixel, u grows to the right and v downwards; camera
//! matrices use this convention. Backends that report another convention (the AprilTag 3 C
//! library reports corners +0.5 px from it) convert at their boundary.

#![warn(missing_docs)]

mod pinhole;

pub use pinhole::Intrinsics;
