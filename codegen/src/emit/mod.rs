//! Outputs of a design: design.json, tables.rs, report.md and plots, written
//! atomically (into a temporary directory renamed at the end) so that a failure
//! leaves nothing half-written.

pub mod json;
pub mod plot;
pub mod report;
pub mod tables;

use crate::design::Design;
use crate::error::DesignError;
use crate::pipeline::Verified;
use std::path::{Path, PathBuf};

/// Plots of the 2-D sets: one PNG per subsystem, one panel per local mode.
pub fn plots(d: &Design, dir: &Path) -> Result<Vec<PathBuf>, DesignError> {
    let mut out = Vec::new();
    for (i, (sub, sd)) in d.spec.subsystems.iter().zip(&d.subsystems).enumerate() {
        if sub.nx() != 2 {
            continue;
        }
        let layer = |label: &str, p: &crate::poly::Polytope| plot::Layer {
            label: label.to_string(),
            vertices: p.vertices().into_iter().map(|v| [v[0], v[1]]).collect(),
            filled: true,
        };
        let panels: Vec<(String, Vec<plot::Layer>)> = sd
            .modes
            .iter()
            .map(|m| {
                (
                    format!("subsystem {}, mode N = {}", i + 1, m.name),
                    vec![
                        layer("X", &sub.x),
                        layer("E", &sd.e),
                        layer("X^", &m.xhat),
                        layer("dE", &m.de),
                        layer("Xf", &m.xf),
                        layer("T", &m.t),
                        layer("Z", &m.z),
                    ],
                )
            })
            .collect();
        let path = dir.join(format!("sets_subsystem{}.png", i + 1));
        let cols = panels.len().clamp(1, 4);
        plot::plot_panels(
            &path,
            &format!("{}: sets of subsystem {}", d.spec.name, i + 1),
            cols,
            &panels,
        )
        .map_err(|message| DesignError::Plot {
            path: path.clone(),
            message,
        })?;
        out.push(path);
    }
    Ok(out)
}

/// Refuse an output directory that exists, is not empty and holds no design
/// (checked before designing, and again before writing).
pub fn check_output_dir(out: &Path) -> Result<(), DesignError> {
    let io = |e: std::io::Error, p: &Path| DesignError::io(p, e);
    if out.exists() {
        let marker = out.join("design.json");
        let empty = std::fs::read_dir(out)
            .map_err(|e| io(e, out))?
            .next()
            .is_none();
        if !marker.exists() && !empty {
            return Err(DesignError::NotADesignDirectory {
                path: out.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Write every output of a verified design into `out` (atomically).
pub fn write_outputs(v: &Verified, out: &Path, with_plots: bool) -> Result<(), DesignError> {
    let (d, lowered, checks) = (&v.design, &v.lowered, &v.checks);
    let io = |e: std::io::Error, p: &Path| DesignError::io(p, e);
    check_output_dir(out)?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| io(e, parent))?;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| io(e, &tmp))?;
    let result = (|| {
        let json = json::design_json(d, lowered, checks, &v.dwell)?;
        let text = serde_json::to_string_pretty(&json).map_err(|e| DesignError::Json {
            path: tmp.join("design.json"),
            source: std::sync::Arc::new(e),
        })? + "\n";
        let write = |file: &str, text: String| {
            let path = tmp.join(file);
            std::fs::write(&path, text).map_err(|e| io(e, &path))
        };
        write("design.json", text)?;
        write("tables.rs", tables::tables_rs(d, lowered)?)?;
        write("report.md", report::report_md(d, lowered, checks, &v.dwell))?;
        if with_plots {
            plots(d, &tmp)?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(|e| io(e, out))?;
    }
    std::fs::rename(&tmp, out).map_err(|e| io(e, out))
}
