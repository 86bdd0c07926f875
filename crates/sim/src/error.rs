//! The simulator's errors: each names the recording or file concerned.

use gazenav_data::DataError;

/// Why simulating a recording or computing its statistics failed.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Reading or writing a recording's files failed (the message names the file, and the line
    /// or record where there is one).
    #[error(transparent)]
    Data(#[from] DataError),
    /// The recording's folder could not be created in the dataset folder.
    #[error("creating recording {id}: {source}")]
    Create {
        /// The recording id.
        id: String,
        /// What went wrong, with the path.
        #[source]
        source: DataError,
    },
    /// A recording has fewer than three positions, too few for a walker track.
    #[error("{id}: no positions")]
    NoPositions {
        /// The recording id.
        id: String,
    },
}

/// Result alias of the simulator.
pub type Result<T> = std::result::Result<T, SimError>;
