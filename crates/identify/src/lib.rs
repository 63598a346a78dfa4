//! Identification of serial robots (Dombre & Khalil, chapter 1).
//!
//! * [`calibration`]: geometric calibration (section 1.4): the complete Khalil-Kleinfinger
//!   parameter set of Table 1.2 (base Z, joints with Hayati's beta, tool E), the generalised
//!   differential model Psi [1.49]-[1.54], numeric identifiability (order-respecting column
//!   selection), iterated least-squares and Levenberg-Marquardt calibration from pose, position,
//!   autonomous (pairs of configurations) and plane measurements with their statistics
//!   [1.68]-[1.72], and error compensation (section 1.4.6).
//!
//! The crate sits above `kinesight-robot` (layer 2): it builds [`kinesight_robot::Robot`]s from
//! identified parameters and uses their models, and never the other way round.

#![warn(missing_docs)]

pub mod calibration;

// Dynamic identification: base inertial parameters (section 1.5.3) and identification (1.6).
pub mod base_parameters;
pub mod identification;
