//! Errors of the learning library.

/// What can stop training or acting.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A tensor operation failed (shapes, dtypes).
    #[error("tensor operation failed: {0}")]
    Candle(#[from] candle_core::Error),
    /// A loss or a parameter became NaN or infinite.
    #[error("non-finite {term} at update {update} (environment step {env_step}); training stopped")]
    NonFinite {
        /// Which loss or parameter.
        term: String,
        /// Gradient-step counter.
        update: u64,
        /// Environment-step counter.
        env_step: u64,
    },
    /// A checkpoint does not fit the networks.
    #[error("checkpoint does not match: {0}")]
    Checkpoint(String),
    /// A discrete action id outside the action set.
    #[error("discrete action id {id} is outside the {count}-action set")]
    ActionId {
        /// The id.
        id: usize,
        /// Actions in the set.
        count: usize,
    },
    /// An observation of the wrong length.
    #[error("observation has {got} entries, the network expects {expected}")]
    ObservationLength {
        /// Entries given.
        got: usize,
        /// Entries expected.
        expected: usize,
    },
    /// A learner configuration or a step that the learner cannot work with.
    #[error("{0}")]
    Unsupported(String),
}
