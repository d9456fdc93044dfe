//! Regenerate the static tables from the plant spec: design, verify, emit
//! `$OUT_DIR/tables.rs`. Cargo reruns this when the spec or DSWMPC_SPEC changes.
//! With DSWMPC_TABLES_RS set, the tables are that file (a tables.rs that
//! `dswmpc-codegen design` wrote), copied, not designed; without the `design`
//! feature that is the only way.

use std::path::{Path, PathBuf};

/// A path from the environment: absolute, or relative to the workspace root.
fn env_path(value: std::ffi::OsString) -> Result<PathBuf, String> {
    let p = PathBuf::from(value);
    if p.is_absolute() {
        return Ok(p);
    }
    let manifest_dir =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").map_err(|e| e.to_string())?);
    Ok(manifest_dir.join("..").join(p))
}

#[cfg(feature = "design")]
fn spec_path() -> Result<PathBuf, String> {
    let manifest_dir =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").map_err(|e| e.to_string())?);
    println!("cargo:rerun-if-env-changed=DSWMPC_SPEC");
    if let Some(v) = std::env::var_os("DSWMPC_SPEC") {
        return env_path(v);
    }
    let manifest = manifest_dir.join("Cargo.toml");
    println!("cargo:rerun-if-changed={}", manifest.display());
    let text =
        std::fs::read_to_string(&manifest).map_err(|e| format!("{}: {e}", manifest.display()))?;
    let value: toml::Value =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", manifest.display()))?;
    let rel = value
        .get("package")
        .and_then(|p| p.get("metadata"))
        .and_then(|m| m.get("dswmpc"))
        .and_then(|d| d.get("spec"))
        .and_then(|s| s.as_str())
        .ok_or_else(|| {
            format!(
                "{}: no package.metadata.dswmpc.spec and no DSWMPC_SPEC",
                manifest.display()
            )
        })?;
    Ok(manifest_dir.join(rel))
}

fn run() -> Result<(), String> {
    println!("cargo:rerun-if-env-changed=DSWMPC_TABLES_RS");
    let text = match std::env::var_os("DSWMPC_TABLES_RS") {
        Some(v) => {
            let p = env_path(v)?;
            println!("cargo:rerun-if-changed={}", p.display());
            std::fs::read_to_string(&p)
                .map_err(|e| format!("DSWMPC_TABLES_RS={}: {e}", p.display()))?
        }
        None => designed()?,
    };
    let out = PathBuf::from(std::env::var("OUT_DIR").map_err(|e| e.to_string())?);
    write_if_changed(&out.join("tables.rs"), &text)
}

/// The spec's tables.rs: designed, verified and emitted here.
#[cfg(feature = "design")]
fn designed() -> Result<String, String> {
    let spec_path = spec_path()?;
    println!("cargo:rerun-if-changed={}", spec_path.display());
    let spec = dswmpc_codegen::spec::read_spec(&spec_path).map_err(|e| e.to_string())?;
    let v = dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::design::NoProgress)
        .map_err(|e| e.to_string())?;
    dswmpc_codegen::emit::tables::tables_rs(&v.design, &v.lowered).map_err(|e| e.to_string())
}

#[cfg(not(feature = "design"))]
fn designed() -> Result<String, String> {
    Err(
        "built without the `design` feature, so DSWMPC_TABLES_RS must name the tables: \
         the tables.rs that `dswmpc-codegen design SPEC --out DIR` writes in DIR"
            .into(),
    )
}

/// Leave the file alone when the bytes are the same, so nothing downstream rebuilds.
fn write_if_changed(path: &Path, text: &str) -> Result<(), String> {
    if std::fs::read_to_string(path).ok().as_deref() == Some(text) {
        return Ok(());
    }
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn main() {
    if let Err(e) = run() {
        eprintln!("dswmpc-tables: cannot generate the tables: {e}");
        std::process::exit(1);
    }
}
