//! The files of a run: `trajectory.csv` (one row per step and subsystem) and
//! `summary.json` (the paper's SSE, violations, infeasible QPs, fallbacks, the
//! final norm), written into a staging directory that replaces the output
//! directory only when everything is written (nothing half-written).

use crate::error::AppError;
use crate::plant::Plant;
use crate::record::{RowQp, RowStatus, Run, Sse, Summary};
use nalgebra::DVector;
use std::path::{Path, PathBuf};

/// The summary of a run, checked against the plant's constraints.
pub fn summarize(run: &Run, plant: &Plant, iteration_bound: u16) -> Summary {
    let mut violations = 0;
    for r in &run.rows {
        let x = DVector::from_vec(r.x.clone());
        let u = DVector::from_vec(r.u.clone());
        if !plant.admissible(r.subsystem, &x, &u) {
            violations += 1;
        }
    }
    for (i, x) in run.final_x.iter().enumerate() {
        if plant.state_violation(i, &DVector::from_vec(x.clone())) > crate::plant::CONSTRAINT_TOL {
            violations += 1;
        }
    }
    let infeasible = run
        .rows
        .iter()
        .filter(|r| r.qp_status == RowQp::Infeasible)
        .count();
    let fallbacks = run
        .rows
        .iter()
        .filter(|r| r.status != RowStatus::Optimal)
        .count();
    let final_norm = run
        .final_x
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let n = run.rows.len().max(1) as f64;
    Summary {
        controller: run.controller.clone(),
        spec: run.spec_name.clone(),
        steps: run.rows.iter().map(|r| r.t + 1).max().unwrap_or(0),
        feasible_design: true,
        error: None,
        startup: run.startup.clone(),
        sse: Sse::of(run),
        violations,
        infeasible,
        fallbacks,
        replans: run.rows.iter().filter(|r| r.replanned).count(),
        alarms: run.rows.iter().filter(|r| r.alarm != 0).count(),
        final_norm,
        max_iterations: run.rows.iter().map(|r| r.iterations).max().unwrap_or(0),
        iteration_bound,
        mean_solve_ns: run.rows.iter().map(|r| r.solve_ns as f64).sum::<f64>() / n,
        max_solve_ns: run.rows.iter().map(|r| r.solve_ns).max().unwrap_or(0),
        mean_tick_us: run.tick_ns.iter().sum::<u64>() as f64
            / 1e3
            / run.tick_ns.len().max(1) as f64,
        max_tick_us: run.tick_ns.iter().max().map_or(0, |n| n / 1000),
        stability: run.stability.clone(),
    }
}

/// The summary of a controller whose design is infeasible for the spec.
pub fn infeasible_summary(controller: &str, spec: &str, error: String) -> Summary {
    Summary {
        controller: controller.into(),
        spec: spec.into(),
        steps: 0,
        feasible_design: false,
        error: Some(error),
        startup: "none".into(),
        sse: Sse {
            total: f64::NAN,
            per_state: Vec::new(),
        },
        violations: 0,
        infeasible: 0,
        fallbacks: 0,
        replans: 0,
        alarms: 0,
        final_norm: f64::NAN,
        max_iterations: 0,
        iteration_bound: 0,
        mean_solve_ns: 0.0,
        max_solve_ns: 0,
        mean_tick_us: 0.0,
        max_tick_us: 0,
        stability: None,
    }
}

/// trajectory.csv: header and one line per step and subsystem; columns
/// x1..xn and u1..um up to the largest dimensions (empty where a subsystem has
/// fewer), then the nominal state, statuses, iterations, solve time, whether
/// the node re-planned at a switch (0/1) and its Heartbeat's alarm bits.
pub fn trajectory_csv(run: &Run) -> String {
    let nx = run.dims.iter().map(|d| d.0).max().unwrap_or(0);
    let nu = run.dims.iter().map(|d| d.1).max().unwrap_or(0);
    let mut head = vec!["t".to_string(), "subsystem".into(), "mode".into()];
    head.extend((1..=nx).map(|k| format!("x{k}")));
    head.extend((1..=nu).map(|k| format!("u{k}")));
    head.extend((1..=nx).map(|k| format!("xnom{k}")));
    head.extend(
        [
            "status",
            "qp_status",
            "iterations",
            "solve_ns",
            "replanned",
            "alarm",
        ]
        .map(String::from),
    );
    let mut out = head.join(",");
    out.push('\n');
    let cells = |v: &[f64], n: usize| -> Vec<String> {
        (0..n)
            .map(|k| v.get(k).map(|x| format!("{x:.9e}")).unwrap_or_default())
            .collect()
    };
    for r in &run.rows {
        let mut line = vec![
            r.t.to_string(),
            (r.subsystem + 1).to_string(),
            run.topology_names
                .get(r.topology)
                .cloned()
                .unwrap_or_default(),
        ];
        line.extend(cells(&r.x, nx));
        line.extend(cells(&r.u, nu));
        line.extend(cells(&r.x_nominal, nx));
        line.push(r.status.as_str().to_string());
        line.push(r.qp_status.as_str().to_string());
        line.push(r.iterations.to_string());
        line.push(r.solve_ns.to_string());
        line.push(u8::from(r.replanned).to_string());
        line.push(r.alarm.to_string());
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// An I/O error on `path`, as the commands report it (`PATH: ERROR`).
fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> AppError + '_ {
    move |e| AppError::io(format!("{}: {e}", path.display()))
}

/// Refuse to replace a directory that is not a run's output (no summary.json
/// and not empty).
pub fn check_output_dir(out: &Path) -> Result<(), AppError> {
    if out.exists() {
        let is_run = [
            "summary.json",
            "runs.json",
            "montecarlo.json",
            "falsify.json",
        ]
        .iter()
        .any(|f| out.join(f).exists());
        let empty = std::fs::read_dir(out).map_err(io_at(out))?.next().is_none();
        if !is_run && !empty {
            return Err(AppError::io(format!(
                "{} exists and is not a run's output directory (no summary.json); refusing to replace it",
                out.display()
            )));
        }
    }
    Ok(())
}

/// A staging directory beside `out`; [`commit`] moves it into place.
pub fn staging(out: &Path) -> Result<PathBuf, AppError> {
    check_output_dir(out)?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(io_at(parent))?;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io_at(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(io_at(&tmp))?;
    Ok(tmp)
}

/// Replace `out` by the finished staging directory.
pub fn commit(tmp: &Path, out: &Path) -> Result<(), AppError> {
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(io_at(out))?;
    }
    std::fs::rename(tmp, out).map_err(io_at(out))
}

/// Write the run's files into `dir`.
pub fn write_run(dir: &Path, run: Option<&Run>, summary: &Summary) -> Result<(), AppError> {
    std::fs::create_dir_all(dir).map_err(io_at(dir))?;
    if let Some(run) = run {
        let p = dir.join("trajectory.csv");
        std::fs::write(&p, trajectory_csv(run)).map_err(io_at(&p))?;
    }
    if let Some(bus) = run.and_then(|r| r.bus.as_ref()) {
        let p = dir.join("bus.json");
        let text = serde_json::to_string_pretty(bus).map_err(|e| AppError::io(e.to_string()))?;
        std::fs::write(&p, text + "\n").map_err(io_at(&p))?;
    }
    let p = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(|e| AppError::io(e.to_string()))?;
    std::fs::write(&p, text + "\n").map_err(io_at(&p))
}

/// A campaign's report whose runs at fault can be replayed: the report's
/// file name in the output directory, and per case its directory (relative
/// to the output), x0 CSV and switching CSV.
pub trait ReplayCases: serde::Serialize {
    const FILE: &'static str;
    fn cases(&self) -> Vec<(String, &str, &str)>;
}

/// Write `report` as pretty JSON and its cases into `out`
/// ([`write_replay_report`]).
pub fn write_campaign<R: ReplayCases>(report: &R, out: &Path) -> Result<(), AppError> {
    let text = serde_json::to_string_pretty(report).map_err(|e| AppError::io(e.to_string()))?;
    write_replay_report(out, R::FILE, &text, &report.cases())
}

/// Write a campaign's report into `out` (replacing it only when all is
/// written): `json_name` with `json`, and per case a directory (relative to
/// `out`) with the `x0.csv` and `switching.csv` that `dswmpc-sim run` replays.
pub fn write_replay_report(
    out: &Path,
    json_name: &str,
    json: &str,
    cases: &[(String, &str, &str)],
) -> Result<(), AppError> {
    let tmp = staging(out)?;
    let write = || -> std::io::Result<()> {
        std::fs::write(tmp.join(json_name), format!("{json}\n"))?;
        for (dir, x0, switching) in cases {
            let dir = tmp.join(dir);
            std::fs::create_dir_all(&dir)?;
            std::fs::write(dir.join("x0.csv"), x0)?;
            std::fs::write(dir.join("switching.csv"), switching)?;
        }
        Ok(())
    };
    match write() {
        Ok(()) => commit(&tmp, out),
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(AppError::io(format!("{}: {e}", out.display())))
        }
    }
}
