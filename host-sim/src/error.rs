//! The error of a command: what kind of failure, and its message. The kind
//! gives the exit code of `dswmpc-sim` (README, "Exit codes").

/// Why a command failed, with the message it prints (`dswmpc-sim: MESSAGE`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AppError {
    /// Bad input: a spec, switching signal, x0, tables or log file, or a flag
    /// (exit code 2; nothing is written).
    #[error("{0}")]
    Input(String),
    /// The design is infeasible (exit code 3).
    #[error("{0}")]
    Design(String),
    /// An output cannot be written, or a bus cannot be opened or used (exit
    /// code 4).
    #[error("{0}")]
    Io(String),
    /// A guarantee run failed: a violation, an infeasible QP, a fallback, an
    /// alarm or a failed check of the stability witness (exit code 5).
    #[error("{0}")]
    Guarantee(String),
    /// A replayed log's outputs differ from the logged ones (exit code 5).
    #[error("{0}")]
    ReplayDiffers(String),
}

impl AppError {
    pub fn input(m: impl Into<String>) -> Self {
        AppError::Input(m.into())
    }
    pub fn design(m: impl Into<String>) -> Self {
        AppError::Design(m.into())
    }
    pub fn io(m: impl Into<String>) -> Self {
        AppError::Io(m.into())
    }

    /// The exit code of the command that failed so.
    pub fn exit_code(&self) -> u8 {
        match self {
            AppError::Input(_) => 2,
            AppError::Design(_) => 3,
            AppError::Io(_) => 4,
            AppError::Guarantee(_) | AppError::ReplayDiffers(_) => 5,
        }
    }

    /// The message (without the `dswmpc-sim: ` prefix).
    pub fn message(&self) -> &str {
        match self {
            AppError::Input(m)
            | AppError::Design(m)
            | AppError::Io(m)
            | AppError::Guarantee(m)
            | AppError::ReplayDiffers(m) => m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::AppError;

    #[test]
    fn the_kind_gives_the_exit_code() {
        let cases = [
            (AppError::input("a"), 2),
            (AppError::design("b"), 3),
            (AppError::io("c"), 4),
            (AppError::Guarantee("d".into()), 5),
            (AppError::ReplayDiffers("e".into()), 5),
        ];
        for (e, code) in cases {
            assert_eq!(e.exit_code(), code, "{e:?}");
            assert_eq!(e.to_string(), e.message());
        }
    }
}
