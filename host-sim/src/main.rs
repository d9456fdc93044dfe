//! The `dswmpc-sim` command (a placeholder until the closed loop is wired).
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    eprintln!("dswmpc-sim: not yet wired");
    std::process::ExitCode::FAILURE
}
