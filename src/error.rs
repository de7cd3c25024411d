//! The crate's one error type. Every variant names what is wrong and where.

use std::path::PathBuf;

/// An OS error as people read it: "No such file or directory", without Rust's
/// "(os error 2)" suffix.
pub fn os_message(e: &std::io::Error) -> String {
    let s = e.to_string();
    match s.rfind(" (os error ") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

/// Result alias used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in postgrasp, with the file, link, joint or key it concerns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read.
    #[error("{}: cannot read: {}", path.display(), os_message(cause))]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// A file or folder could not be written (nothing half-written is left).
    #[error("{}: cannot write: {}", path.display(), os_message(cause))]
    Write {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// A run would need more memory than its budget: the estimate, and the keys or
    /// flags that drive it.
    #[error("{0}")]
    TooLarge(String),
    /// The URDF is not well-formed XML or misses required elements.
    #[error("{origin}: malformed URDF: {message}")]
    MalformedUrdf { origin: String, message: String },
    /// A link named in the request (or by a joint) does not exist.
    #[error("{origin}: no link named '{link}' ({context})")]
    NoSuchLink {
        origin: String,
        link: String,
        context: String,
    },
    /// The tip is not below the base in the URDF tree.
    #[error(
        "{origin}: no path from base '{base}' to tip '{tip}': '{tip}' is not a descendant of '{base}'"
    )]
    NoPath {
        origin: String,
        base: String,
        tip: String,
    },
    /// A joint on the base-to-tip path has a type we cannot model as one scalar coordinate.
    #[error(
        "{origin}: joint '{joint}' on the path from '{base}' to '{tip}' has type '{kind}', which is not supported (revolute, continuous, prismatic and fixed are)"
    )]
    UnsupportedJoint {
        origin: String,
        joint: String,
        kind: String,
        base: String,
        tip: String,
    },
    /// A moving joint's axis has zero (or non-finite) length.
    #[error("{origin}: joint '{joint}' has a zero or non-finite axis {axis:?}")]
    ZeroAxis {
        origin: String,
        joint: String,
        axis: [f64; 3],
    },
    /// A joint's limits are not usable (lower > upper, NaN).
    #[error("{origin}: joint '{joint}' has invalid limits lower={lower}, upper={upper}")]
    BadLimits {
        origin: String,
        joint: String,
        lower: f64,
        upper: f64,
    },
    /// The URDF is not a tree (a link with two parents, a duplicate name, a cycle).
    #[error("{origin}: not a tree: {message}")]
    NotATree { origin: String, message: String },
    /// A joint vector has the wrong length.
    #[error(
        "joint vector has {got} values but the chain '{base}' -> '{tip}' has {expected} joints"
    )]
    JointCount {
        expected: usize,
        got: usize,
        base: String,
        tip: String,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite { what: String, value: f64 },
    /// A link's collision mesh cannot be found or read.
    #[error("{origin}: link '{link}': collision mesh '{file}': {message}")]
    Mesh {
        origin: String,
        link: String,
        file: String,
        message: String,
    },
    /// An SRDF is malformed or names what the URDF does not have.
    #[error("{}: SRDF: {message}", path.display())]
    Srdf { path: PathBuf, message: String },
    /// A body-point specification cannot be used.
    #[error("body points: {0}")]
    BodyPoints(String),
    /// A scene file (or a file it names) is invalid: which file, which key, what was expected.
    #[error("{}: {key}: {message}", file.display())]
    Scene {
        file: PathBuf,
        key: String,
        message: String,
    },
    /// A cost batch or backend cannot run.
    #[error("cost backend: {0}")]
    Backend(String),
    /// The GPU device was lost (driver reset, GPU removed, destroyed): nothing it held
    /// is usable; a new backend must load the batch again.
    #[error("cost backend: {adapter}: GPU device lost: {reason}")]
    DeviceLost { adapter: String, reason: String },
    /// A request or argument is invalid.
    #[error("{0}")]
    Invalid(String),
}
