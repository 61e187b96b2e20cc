//! Why a scenario was refused: a message naming the key, or the core's own validation error.

use crate::error::Error;
use std::fmt;

/// Why a scenario was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigError {
    /// A bad key or value: the message names it.
    Invalid(String),
    /// An error of the core's own validation (its field names the key).
    Core(Error),
}

impl From<Error> for ConfigError {
    fn from(e: Error) -> Self {
        ConfigError::Core(e)
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Invalid(m) => f.write_str(m),
            ConfigError::Core(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ConfigError {}
