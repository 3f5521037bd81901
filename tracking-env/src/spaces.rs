//! Observation and action spaces, Gymnasium's `Box` in typed form.

/// A box of values in `[low, high]` with a shape.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSpace {
    /// Lowest value.
    pub low: f32,
    /// Highest value.
    pub high: f32,
    /// Dimensions, outermost first.
    pub shape: Vec<usize>,
}

impl BoxSpace {
    /// Number of values.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether the space is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `values` has the right length and lies in the box.
    pub fn contains(&self, values: &[f32]) -> bool {
        values.len() == self.len() && values.iter().all(|v| (self.low..=self.high).contains(v))
    }

    /// [`BoxSpace::contains`] for bytes.
    pub fn contains_u8(&self, values: &[u8]) -> bool {
        values.len() == self.len()
            && values
                .iter()
                .all(|&v| (self.low..=self.high).contains(&(v as f32)))
    }
}
