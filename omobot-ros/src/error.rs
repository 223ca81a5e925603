//! Errors of the ROS bridge.

/// Errors of the node, the conversions and the bag files.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// The ROS master or a TCPROS peer failed.
    #[error("ROS communication: {what}")]
    Ros {
        /// What was being done.
        what: String,
        /// What went wrong.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A message could not be (de)serialised in the ROS 1 wire format.
    #[error("ROS 1 serialisation of {type_name}")]
    Serde {
        /// The message type.
        type_name: &'static str,
        /// What went wrong.
        #[source]
        source: WireError,
    },
    /// An image message has an encoding omobot does not read.
    #[error("image encoding {0:?} is not supported (rgb8, bgr8, rgba8, bgra8, mono8)")]
    Encoding(String),
    /// A message is inconsistent (sizes, steps, counts) or over a bound.
    #[error("invalid {what}: {why}")]
    Invalid {
        /// The message or record.
        what: &'static str,
        /// Why.
        why: String,
    },
    /// A compressed image could not be decoded.
    #[error("compressed image")]
    Decode(#[source] omobot_vision::DecodeError),
    /// The fall detector failed.
    #[error("fall detector")]
    Vision(#[source] omobot_vision::VisionError),
    /// The simulator or the robot's boards failed.
    #[error("robot backend")]
    Backend(#[source] omobot_patrol::BackendError),
    /// The robot could not be set up from its run configuration (its files, the hardware section).
    #[error("robot setup")]
    Setup(#[source] Box<omobot_patrol::RunnerError>),
    /// The patrol mission failed.
    #[error("patrol mission")]
    Mission(#[from] omobot_patrol::MissionError),
    /// The rounds' schedule is invalid (no round, an interval that is not positive).
    #[error("round schedule")]
    Schedule(#[source] Box<omobot_patrol::RunnerError>),
    /// A bag file could not be read or written.
    #[error("bag file {path}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        #[source]
        source: std::io::Error,
    },
    /// A bag file is not a regular file, or is larger than [`crate::MAX_BAG_BYTES`].
    #[error("bag file {}", path.display())]
    BagFile {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: omobot_core::FileError,
    },
    /// A bag file is not a valid ROS bag 2.0 file.
    #[error("bag file: {0}")]
    Bag(String),
    /// An event could not be written as JSON.
    #[error("event JSON")]
    Json(#[source] serde_json::Error),
}

impl RosError {
    /// An [`RosError::Invalid`].
    pub(crate) fn invalid(what: &'static str, why: impl Into<String>) -> Self {
        Self::Invalid { what, why: why.into() }
    }

    /// A [`RosError::Setup`].
    pub(crate) fn setup(error: omobot_patrol::RunnerError) -> Self {
        Self::Setup(Box::new(error))
    }

    /// A [`RosError::Ros`] keeping its cause.
    pub(crate) fn ros(what: impl Into<String>, source: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self::Ros { what: what.into(), source: Box::new(source) }
    }
}

/// A ROS 1 wire-format error of the serialiser (`roslibrust_serde_rosmsg`), kept whole; it is
/// not `Sync` by itself, so it sits behind a mutex to let [`RosError`] cross threads (`anyhow`).
#[derive(Debug)]
pub struct WireError(std::sync::Mutex<roslibrust_serde_rosmsg::Error>);

impl WireError {
    /// The serialiser's error.
    pub fn into_inner(self) -> roslibrust_serde_rosmsg::Error {
        self.0.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

impl From<roslibrust_serde_rosmsg::Error> for WireError {
    fn from(error: roslibrust_serde_rosmsg::Error) -> Self {
        Self(std::sync::Mutex::new(error))
    }
}

impl std::fmt::Display for WireError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0.lock() {
            Ok(e) => write!(f, "{e}"),
            Err(poisoned) => write!(f, "{}", poisoned.get_ref()),
        }
    }
}

impl std::error::Error for WireError {}
