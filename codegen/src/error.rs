//! Errors of the design: each names the subsystem, the mode and the set at
//! fault, the capacity exceeded, or the file that could not be written.

use crate::spec::SpecError;
use std::path::PathBuf;
use std::sync::Arc;

/// Why a design, its lowering or its outputs failed. `Clone` (a design keeps
/// its baselines' errors, and the DeSwMPC's is handed on), so the sources are
/// shared.
#[derive(Debug, Clone, thiserror::Error)]
pub enum DesignError {
    /// The spec itself is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// A design step failed: no feasible set, an empty set, a failed check.
    #[error("design infeasible:{}{} set {set}: {message}", at_subsystem(*.subsystem), at_mode(.mode.as_deref()))]
    Infeasible {
        /// 1-based subsystem index, if the failure is local to one.
        subsystem: Option<usize>,
        /// Mode name (local mode or topology), if the failure is local to one.
        mode: Option<String>,
        /// The set or quantity at fault (for example "Xhat", "Z", "P").
        set: &'static str,
        /// What went wrong.
        message: String,
    },
    /// The lowered tables exceed the capacities of the host's sampling
    /// controller (`lower::HOST_CAPACITY`), so no iteration bound can be
    /// sampled.
    #[error("tables exceed the host capacity:{}{} {capacity} = {need} exceeds the limit {limit} of the controller that samples the QP iteration bound (lower::HOST_CAPACITY)", at_subsystem(*.subsystem), of_tables(*.tables))]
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
    /// The design ran past its time budget (`--max-seconds` in all, or
    /// `--phase-seconds` in one phase, by default
    /// [`crate::design::DEFAULT_PHASE_SECONDS`]).
    #[error(
        "time budget exceeded: {elapsed:.1} s of {limit:.0} s spent, stopped in {phase}; {hint}"
    )]
    Budget {
        /// The phase (progress step) the budget ran out in.
        phase: String,
        /// Seconds spent.
        elapsed: f64,
        /// The budget in seconds.
        limit: f64,
        /// What to change to get a design in the budget.
        hint: String,
    },
    /// Reading or writing a file of the outputs failed.
    #[error("cannot write the outputs: {}: {source}", .path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error.
        source: Arc<std::io::Error>,
    },
    /// The output directory exists and holds something other than a design.
    #[error("cannot write the outputs: {} exists and is not a design output directory (no design.json); refusing to replace it", .path.display())]
    NotADesignDirectory {
        /// The directory.
        path: PathBuf,
    },
    /// A plot could not be drawn.
    #[error("cannot write the outputs: {message}")]
    Plot {
        /// The PNG file.
        path: PathBuf,
        /// The plotting library's error (it names the file).
        message: String,
    },
    /// design.json could not be serialized.
    #[error("cannot write the outputs: {}: {source}", .path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The serializer's error.
        source: Arc<serde_json::Error>,
    },
}

/// " subsystem i," or nothing.
fn at_subsystem(subsystem: Option<usize>) -> String {
    subsystem.map_or(String::new(), |i| format!(" subsystem {i},"))
}

/// " mode m," or nothing.
fn at_mode(mode: Option<&str>) -> String {
    mode.map_or(String::new(), |m| format!(" mode {m},"))
}

/// " T tables," or nothing.
fn of_tables(tables: Option<&str>) -> String {
    tables.map_or(String::new(), |t| format!(" {t} tables,"))
}

/// One of the kernel's node capacities (`dswmpc_kernel::tables::Capacity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Capacity {
    /// States of a subsystem.
    #[error("nx (states)")]
    Nx,
    /// Inputs of a subsystem.
    #[error("nu (inputs)")]
    Nu,
    /// Potential neighbours of a subsystem.
    #[error("neighbours (potential neighbours)")]
    Neighbours,
    /// QP variables nx + N nu of a subsystem.
    #[error("nz (QP variables nx + N nu)")]
    Nz,
    /// Reference window N + 1.
    #[error("window (horizon N + 1)")]
    Window,
}

impl DesignError {
    /// An infeasible design step at a 0-based subsystem, a mode and a set.
    pub fn at(
        subsystem: Option<usize>,
        mode: Option<&str>,
        set: &'static str,
        message: impl Into<String>,
    ) -> Self {
        DesignError::Infeasible {
            subsystem: subsystem.map(|i| i + 1),
            mode: mode.map(str::to_string),
            set,
            message: message.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DesignError::Io {
            path: path.into(),
            source: Arc::new(source),
        }
    }

    /// The process exit code of the CLI: 2 bad spec, 3 design, 4 outputs,
    /// 5 time budget.
    pub fn exit_code(&self) -> u8 {
        match self {
            DesignError::Spec(_) => 2,
            DesignError::Infeasible { .. } | DesignError::Capacity { .. } => 3,
            DesignError::Io { .. }
            | DesignError::NotADesignDirectory { .. }
            | DesignError::Plot { .. }
            | DesignError::Json { .. } => 4,
            DesignError::Budget { .. } => 5,
        }
    }
}

impl From<dswmpc_host::file::WriteError> for DesignError {
    fn from(e: dswmpc_host::file::WriteError) -> Self {
        DesignError::Io {
            path: e.path,
            source: e.source,
        }
    }
}
