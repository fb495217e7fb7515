//! What every reader yields: sample times and named channels of equal length.

/// One named signal, one value per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The channel's name (a joint name, or an axis such as `x`).
    pub name: String,
    /// One value per sample.
    pub values: Vec<f64>,
}

/// Samples of several channels at common times.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Seconds from the first sample, strictly increasing, starting at 0.
    pub time: Vec<f64>,
    /// The channels, each as long as `time`.
    pub channels: Vec<Series>,
}

impl Recording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The channel called `name`.
    pub fn channel(&self, name: &str) -> Option<&Series> {
        self.channels.iter().find(|c| c.name == name)
    }
}
