//! Will hold the `VecEnv` and `Trainer` traits, GAE (Eq. 6), clipped PPO (Eq. 5) and the auxiliary losses (Eq. 14, 19, 20).
//!
//! This crate is a placeholder in the workspace: its issue fills it. Nothing is implemented yet.
