//! [`ParamLayout`]: where each named parameter of Table A1 lives in the fast engine's one
//! flat parameter vector.

use std::ops::Range;

use crate::config::TrackerNetConfig;

/// One parameter tensor inside the flat vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamSlot {
    /// Its stable (PyTorch) name, as in [`TrackerNetConfig::parameter_shapes`].
    pub name: String,
    /// Its shape.
    pub shape: Vec<usize>,
    /// Where it starts in the flat vector.
    pub offset: usize,
    /// Number of values.
    pub len: usize,
}

/// Every weight and bias except the log-std, concatenated in sorted name order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamLayout {
    /// The slots, in flat order.
    pub slots: Vec<ParamSlot>,
    /// Total length.
    pub len: usize,
}

impl ParamLayout {
    /// The layout for an architecture.
    pub fn new(cfg: &TrackerNetConfig) -> Self {
        let mut slots = Vec::new();
        let mut offset = 0;
        for (name, shape) in cfg.parameter_shapes() {
            if name == "log_std" {
                continue;
            }
            let len = shape.iter().product();
            slots.push(ParamSlot {
                name,
                shape,
                offset,
                len,
            });
            offset += len;
        }
        Self { slots, len: offset }
    }

    /// The range of a named parameter (`None` for an unknown name).
    pub fn range(&self, name: &str) -> Option<Range<usize>> {
        self.slots
            .iter()
            .find(|s| s.name == name)
            .map(|s| s.offset..s.offset + s.len)
    }

    pub(crate) fn r(&self, name: &str) -> Range<usize> {
        self.range(name)
            .unwrap_or_else(|| unreachable!("parameter {name} is in every layout"))
    }
}
