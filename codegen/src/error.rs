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
    /// The lowered tables exceed the capacities of the host's sampling
    /// controller (`lower::HOST_CAPACITY`), so no iteration bound can be
    /// sampled.
    Capacity {
        /// 1-based subsystem index; None for a plant-wide capacity (the window).
        subsystem: Option<usize>,
        /// Which tables (e.g. "DeSwMPC"); None for the DSwMPC's.
        tables: Option<&'static str>,
        /// The capacity exceeded.
        capacity: Capacity,
        /// What the tables need.
        need: usize,
        /// The host's limit.
        limit: usize,
    },
    /// Writing the outputs failed.
    Io(String),
}

/// One of the kernel's node capacities (`dswmpc_kernel::tables::Capacity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Capacity {
    /// States of a subsystem.
    Nx,
    /// Inputs of a subsystem.
    Nu,
    /// Potential neighbours of a subsystem.
    Neighbours,
    /// QP variables nx + N nu of a subsystem.
    Nz,
    /// Reference window N + 1.
    Window,
}

impl std::fmt::Display for Capacity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Capacity::Nx => "nx (states)",
            Capacity::Nu => "nu (inputs)",
            Capacity::Neighbours => "neighbours (potential neighbours)",
            Capacity::Nz => "nz (QP variables nx + N nu)",
            Capacity::Window => "window (horizon N + 1)",
        })
    }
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
            DesignError::Infeasible { .. } | DesignError::Capacity { .. } => 3,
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
            DesignError::Capacity {
                subsystem,
                tables,
                capacity,
                need,
                limit,
            } => {
                write!(f, "tables exceed the host capacity:")?;
                if let Some(i) = subsystem {
                    write!(f, " subsystem {i},")?;
                }
                if let Some(t) = tables {
                    write!(f, " {t} tables,")?;
                }
                write!(
                    f,
                    " {capacity} = {need} exceeds the limit {limit} of the controller that samples the QP iteration bound (lower::HOST_CAPACITY)"
                )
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
