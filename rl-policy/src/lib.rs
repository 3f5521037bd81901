//! Will hold the `Policy` trait and the network of Table A1 (CBAM spatial encoder, feature-difference temporal encoder, actor and critic).
//!
//! This crate is a placeholder in the workspace: its issue fills it. Nothing is implemented yet.
