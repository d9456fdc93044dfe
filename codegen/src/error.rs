//! Errors of the design: each names the subsystem, the mode and the set at fault.

use crate::spec::SpecError;

#[derive(Debug, Clone)]
pub enum DesignError {
    /// The spec itself is invalid.
    Spec(SpecError),
    /// A design step failed: no feasible set, an empty set, a failed check.
    Infeasible {
        /// 1-based subsystem index, if the failure is local to one.
        subsystem: Option<usize>,
        /// Mode name (local mode or topology), if the failure is local to one.
        mode: Option<String>,
        /// The set or quantity at fault (for example "Xhat", "Z", "P").
        set: String,
        message: String,
    },
    /// Writing the outputs failed.
    Io(String),
}

impl DesignError {
    pub fn at(
        subsystem: Option<usize>,
        mode: Option<&str>,
        set: &str,
        message: impl Into<String>,
    ) -> Self {
        DesignError::Infeasible {
            subsystem: subsystem.map(|i| i + 1),
            mode: mode.map(str::to_string),
            set: set.to_string(),
            message: message.into(),
        }
    }

    pub fn exit_code(&self) -> u8 {
        match self {
            DesignError::Spec(_) => 2,
            DesignError::Infeasible { .. } => 3,
            DesignError::Io(_) => 4,
        }
    }
}

impl std::fmt::Display for DesignError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DesignError::Spec(e) => write!(f, "{e}"),
            DesignError::Infeasible {
                subsystem,
                mode,
                set,
                message,
            } => {
                write!(f, "design infeasible:")?;
                if let Some(i) = subsystem {
                    write!(f, " subsystem {i},")?;
                }
                if let Some(m) = mode {
                    write!(f, " mode {m},")?;
                }
                write!(f, " set {set}: {message}")
            }
            DesignError::Io(m) => write!(f, "cannot write the outputs: {m}"),
        }
    }
}

impl std::error::Error for DesignError {}

impl From<SpecError> for DesignError {
    fn from(e: SpecError) -> Self {
        DesignError::Spec(e)
    }
}
