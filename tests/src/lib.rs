//! Cross-crate integration tests of dswmpc (in `tests/`), and what they share.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The `dswmpc-codegen` binary, built once per test run.
///
/// A test of one crate cannot name another crate's binary (`CARGO_BIN_EXE_*` is
/// only set for the binary's own package), so it is built with the profile of this
/// test (this executable lives in `target/<profile>/deps/`) and found next to it.
/// Building even when a binary is there keeps a stale one from being tested; when
/// it is up to date (as after `cargo test --workspace`) this costs a fraction of a
/// second.
pub fn codegen_binary() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().unwrap();
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target/<profile>/deps/<test>");
        let target_dir = profile_dir.parent().expect("target/<profile>");
        let profile = profile_dir.file_name().unwrap().to_str().unwrap();
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.current_dir(workspace())
            // all the workspace's binaries: `-p dswmpc-codegen` alone would
            // resolve other features than the test run did and build the
            // design stack a second time
            .args(["build", "--quiet", "--workspace", "--bins"])
            .arg("--target-dir")
            .arg(target_dir);
        match profile {
            "debug" => {}
            "release" => {
                cmd.arg("--release");
            }
            other => {
                cmd.args(["--profile", other]);
            }
        }
        let status = cmd.status().expect("run cargo build");
        assert!(
            status.success(),
            "cargo build of dswmpc-codegen failed: {status}"
        );
        let bin = profile_dir.join(format!("dswmpc-codegen{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.is_file(), "{} not found after the build", bin.display());
        bin
    })
}
