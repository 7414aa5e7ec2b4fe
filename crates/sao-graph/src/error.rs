//! The crate's one error type.

/// Everything that can go wrong building or running a [`crate::Graph`].
/// Build-time errors (`MissingInput`, `MissingOutput`, `Cycle`,
/// `DuplicateWriter`) name the node and the resource.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GraphError {
    /// A node reads a resource that no node in the graph writes.
    #[error("node `{node}` reads `{resource}`, which no node writes")]
    MissingInput {
        /// The reading node.
        node: &'static str,
        /// The resource it reads.
        resource: &'static str,
    },
    /// The requested final output is written by no node.
    #[error("the requested output `{resource}` is written by no node")]
    MissingOutput {
        /// The requested resource.
        resource: &'static str,
    },
    /// A node depends, through `resource`, on its own output.
    #[error("cycle: node `{node}` reads `{resource}`, which depends on `{node}`'s own output")]
    Cycle {
        /// The node met twice on one dependency path.
        node: &'static str,
        /// The resource through which it is met again.
        resource: &'static str,
    },
    /// Two nodes write the same resource.
    #[error("`{resource}` is written by both `{first}` and `{second}`")]
    DuplicateWriter {
        /// The resource.
        resource: &'static str,
        /// The first writer, in registration order.
        first: &'static str,
        /// The second writer.
        second: &'static str,
    },
    /// The frame size is 0 or above the device's largest texture side.
    #[error("frame size {width}x{height} is invalid: each side must be 1..={max}")]
    InvalidSize {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// The device's `max_texture_dimension_2d`.
        max: u32,
    },
    /// The SAO node rejected its inputs or settings.
    #[error("node `{node}`: {source}")]
    Sao {
        /// The node wrapping the SaoNode.
        node: &'static str,
        /// The node's error.
        source: sao::SaoError,
    },
    /// A node could not provide a resource it declared (a bug in the node).
    #[error("node `{node}` declared `{resource}` but did not provide it")]
    NotProvided {
        /// The node.
        node: &'static str,
        /// The resource.
        resource: &'static str,
    },
    /// Timestamps were asked for on a device without `TIMESTAMP_QUERY`.
    #[error("timestamps need the TIMESTAMP_QUERY feature on the device")]
    NoTimestamps,
    /// Reading the timestamps back failed.
    #[error("timestamp readback failed: {0}")]
    Readback(String),
}
