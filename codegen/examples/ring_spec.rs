//! Print the generated ring spec of M subsystems
//! (`dswmpc_codegen::spec::generate::ring_spec`) on stdout:
//! `cargo run --release -p dswmpc-codegen --example ring_spec -- M`.

fn main() -> std::process::ExitCode {
    let arg = std::env::args().nth(1).unwrap_or_else(|| "4".into());
    match arg.parse::<usize>() {
        Ok(m) if m >= 3 => {
            print!("{}", dswmpc_codegen::spec::generate::ring_spec(m));
            std::process::ExitCode::SUCCESS
        }
        _ => {
            eprintln!("ring_spec: M must be an integer of at least 3, got `{arg}`");
            std::process::ExitCode::from(2)
        }
    }
}
