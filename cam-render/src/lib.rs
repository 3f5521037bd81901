//! Will hold the `Camera` trait, the pinhole model tilted 30 degrees down, the scene of primitives and the CPU rasteriser (wgpu behind a feature).
//!
//! This crate is a placeholder in the workspace: its issue fills it. Nothing is implemented yet.
