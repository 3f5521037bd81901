//! Helpers shared by the test files.

/// A sidecar with nothing but `extra`.
pub fn sidecar(extra: serde_json::Value) -> rl_policy::Sidecar {
    rl_policy::Sidecar {
        format: rl_policy::checkpoint::FORMAT.into(),
        architecture: serde_json::Value::Null,
        parameter_count: 0,
        step: 0,
        seed: 0,
        extra,
        weights_sha256: None,
    }
}
