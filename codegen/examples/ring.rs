fn main() {
    let m: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(64);
    print!("{}", dswmpc_codegen::spec::generate::ring_spec(m));
}
