//! Will compose the workspace: the tracking environment (reward Eq. 12), baselines, the CLI and the paper's experiments.
//!
//! This crate is a placeholder in the workspace: its issue fills it. Nothing is implemented yet.
