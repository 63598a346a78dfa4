//! Robot control (Dombre & Khalil, chapter 5).
//!
//! * [`joint`]: computed torque in joint space [5.9]-[5.12] and PD + gravity compensation.

#![warn(missing_docs)]

pub mod joint;
