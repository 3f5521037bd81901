//! Will hold the `TargetMotion` trait, the clamped cubic B-spline path generator, speed and colour randomisation and the posed primitives of a walking person (paper Sec. 3.2).
//!
//! This crate is a placeholder in the workspace: its issue fills it. Nothing is implemented yet.
