//! Put memory.x on the linker's search path (cortex-m-rt's link.x includes it),
//! and the recording of the replay image (src/bin/replay.rs) in OUT_DIR: the
//! file named by DSWMPC_REPLAY (absolute, or relative to the repository root,
//! as DSWMPC_SPEC), or an empty file (that image then refuses to run).
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    std::fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");

    println!("cargo:rerun-if-env-changed=DSWMPC_REPLAY");
    let recording = match std::env::var_os("DSWMPC_REPLAY") {
        Some(p) if !p.is_empty() => {
            let p = PathBuf::from(p);
            let p = if p.is_absolute() {
                p
            } else {
                PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"))
                    .join("..")
                    .join(p)
            };
            println!("cargo:rerun-if-changed={}", p.display());
            std::fs::read(&p).unwrap_or_else(|e| panic!("DSWMPC_REPLAY={}: {e}", p.display()))
        }
        _ => Vec::new(),
    };
    // rewrite only on a change, so that nothing relinks for nothing
    let dst = out.join("replay.bin");
    if std::fs::read(&dst).ok().as_deref() != Some(&recording[..]) {
        std::fs::write(&dst, &recording).expect("write replay.bin");
    }
}
