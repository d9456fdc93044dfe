//! Compiles DAQP's C sources (scripts/bench-daqp-sources.sh puts them in
//! target/daqp/daqp-0.11.0/csrc; DAQP_CSRC overrides) and shim.c with the `cc`
//! crate: once in double precision, once in single precision with every global
//! symbol renamed `daqp32_*` (found with `nm` in the double build's archive),
//! so both link into one binary. Without `nm` only the f64 build is made.

use std::path::PathBuf;
use std::process::Command;

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    println!("cargo::rerun-if-env-changed=DAQP_CSRC");
    println!("cargo::rerun-if-changed=shim.c");
    println!("cargo::rustc-check-cfg=cfg(daqp_f32)");
    let csrc = std::env::var_os("DAQP_CSRC")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join("../../../target/daqp/daqp-0.11.0/csrc"));
    let src = csrc.join("src");
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&src) {
        Ok(dir) => dir
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "c"))
            .collect(),
        Err(e) => panic!(
            "DAQP's C sources are not in {} ({e}): run scripts/bench-daqp-sources.sh first \
             (or set DAQP_CSRC to a csrc directory)",
            src.display()
        ),
    };
    files.sort();
    files.push(manifest.join("shim.c"));
    println!("cargo::rerun-if-changed={}", src.display());
    let build = |single: bool| {
        let mut b = cc::Build::new();
        b.include(csrc.join("include"))
            .files(&files)
            .warnings(false);
        if single {
            b.define("DAQP_SINGLE_PRECISION", None);
        }
        b
    };
    build(false).compile("daqp64");

    // the global symbols of the double build, renamed in the single one
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let archive = out_dir.join("libdaqp64.a");
    let out = match Command::new("nm")
        .args(["-g", "--defined-only", "-P"])
        .arg(&archive)
        .output()
    {
        Ok(out) if out.status.success() => out,
        _ => {
            println!(
                "cargo::warning=nm failed on {}: DAQP in double precision only",
                archive.display()
            );
            return;
        }
    };
    let mut syms: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|line| {
            let mut it = line.split_whitespace();
            let (name, kind) = (it.next()?, it.next()?);
            (!name.ends_with(':') && kind.chars().all(|c| c.is_ascii_uppercase()))
                .then(|| name.to_string())
        })
        .collect();
    syms.sort();
    syms.dedup();
    let rename = out_dir.join("daqp32_rename.h");
    let text: String = syms
        .iter()
        .map(|s| format!("#define {s} daqp32_{s}\n"))
        .collect();
    std::fs::write(&rename, text).unwrap();
    let mut f32lib = build(true);
    f32lib.flag("-include").flag(rename.to_str().unwrap());
    f32lib.compile("daqp32");
    println!("cargo::rustc-cfg=daqp_f32");
}
