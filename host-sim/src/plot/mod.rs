//! PNG plots of closed-loop runs with `plotters` (the paper's Figs. 3-12).
//!
//! [`plot_run`] draws, per subsystem, the states (top panel) and inputs (bottom
//! panel) over t with the constraint bounds dashed and the switching instants as
//! grey vertical lines labelled with the new topology; [`plot_comparison`] draws
//! the states of several runs of the same plant, one colour per controller.
//!
//! Text is rendered with `ab_glyph` from a TrueType file found on disk, as in
//! `dswmpc_codegen::emit::plot`, whose font loader, text styles and palette
//! these plots use.

use std::path::{Path, PathBuf};

use dswmpc_codegen::emit::plot::{draw_err, ensure_font, title_font, PALETTE};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::record::Run;

mod panel;

use panel::{draw_panel, HLine, Line};

/// Box bounds of one subsystem for the plot: per state (lo, hi), per input (lo, hi).
///
/// Non-finite bounds (an unbounded direction) are not drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    pub x: Vec<(f64, f64)>,
    pub u: Vec<(f64, f64)>,
}

/// Box bounds from a spec: min/max of each coordinate over X_i and U_i (one LP
/// per coordinate and side, [`dswmpc_codegen::poly::Polytope::bounding_box`]).
pub fn bounds_of(spec: &dswmpc_codegen::spec::Spec) -> Vec<Bounds> {
    spec.subsystems
        .iter()
        .map(|s| {
            let pair = |(lo, hi): (Vec<f64>, Vec<f64>)| lo.into_iter().zip(hi).collect();
            Bounds {
                x: pair(s.x.bounding_box()),
                u: pair(s.u.bounding_box()),
            }
        })
        .collect()
}

/// Pixel size of one image of [`plot_run`].
const RUN_W: u32 = 1000;
const RUN_H: u32 = 900;
/// Pixel size of one panel of [`plot_comparison`].
const CMP_PANEL_W: u32 = 900;
const CMP_PANEL_H: u32 = 520;
/// Height of the figure title band.
const TITLE_H: u32 = 50;

const SWITCH_GREY: RGBColor = RGBColor(150, 150, 150);
const BOUND_GREY: RGBColor = RGBColor(110, 110, 110);

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Per-subsystem PNG `dir/states_inputs_subsystem{i+1}.png`: states (top) and
/// inputs (bottom) over t, bounds dashed, switching instants as grey vertical
/// lines labelled with the topology that starts there. `bounds` is either empty
/// (no bounds drawn) or one entry per subsystem. Returns the written paths.
pub fn plot_run(run: &Run, bounds: &[Bounds], dir: &Path) -> Result<Vec<PathBuf>, String> {
    check_run(run)?;
    check_bounds(bounds, run)?;
    ensure_font()?;
    std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    let steps = steps_of(run);
    let x_range = 0.0..(steps.max(1) as f64);
    let switches = switches_of(run);
    let mut written = Vec::with_capacity(run.dims.len());
    for (i, &(nx, nu)) in run.dims.iter().enumerate() {
        let path = dir.join(format!("states_inputs_subsystem{}.png", i + 1));
        // the k-th curve of a panel, in the k-th colour
        let line = |label: String, k: usize, pts| Line {
            label,
            colour: colour(k),
            pts,
            marker: 0,
        };
        let states: Vec<Line> = (0..nx)
            .map(|k| line(format!("x{}", k + 1), k, state_points(run, i, k)))
            .collect();
        let inputs: Vec<Line> = (0..nu)
            .map(|k| line(format!("u{}", k + 1), k, input_points(run, i, k)))
            .collect();
        let b = bounds.get(i);
        let hl = |bs: &[(f64, f64)]| -> Vec<HLine> {
            bs.iter()
                .enumerate()
                .flat_map(|(k, &(lo, hi))| {
                    [lo, hi].into_iter().map(move |y| HLine {
                        y,
                        colour: colour(k),
                    })
                })
                .filter(|h| h.y.is_finite())
                .collect()
        };
        let x_bounds = b.map(|b| hl(&b.x)).unwrap_or_default();
        let u_bounds = b.map(|b| hl(&b.u)).unwrap_or_default();

        {
            let root = BitMapBackend::new(&path, (RUN_W, RUN_H)).into_drawing_area();
            let title = format!(
                "{} ({}), subsystem {}",
                run.spec_name,
                run.controller,
                i + 1
            );
            let body = draw_title(&root, &title).map_err(|e| draw_err(&path, e))?;
            let (top, bottom) = body.split_vertically((RUN_H - TITLE_H) / 2);
            draw_panel(&top, "States", "x", &x_range, &states, &x_bounds, &switches)
                .map_err(|e| draw_err(&path, e))?;
            draw_panel(
                &bottom, "Inputs", "u", &x_range, &inputs, &u_bounds, &switches,
            )
            .map_err(|e| draw_err(&path, e))?;
            root.present().map_err(|e| draw_err(&path, e))?;
        }
        written.push(path);
    }
    Ok(written)
}

/// One PNG `dir/file_name` comparing several runs of the same plant: a grid
/// (up to 2 columns) with one panel per subsystem, the state components over t,
/// one colour per controller (components told apart by markers), the state
/// bounds dashed grey. `bounds` is either empty or one entry per subsystem.
pub fn plot_comparison(
    runs: &[&Run],
    bounds: &[Bounds],
    dir: &Path,
    file_name: &str,
) -> Result<PathBuf, String> {
    let first = runs.first().ok_or("plot_comparison: no runs")?;
    for r in runs {
        check_run(r)?;
        if r.dims != first.dims {
            return Err(format!(
                "plot_comparison: run {:?} has dimensions {:?}, run {:?} has {:?}",
                r.controller, r.dims, first.controller, first.dims
            ));
        }
    }
    check_bounds(bounds, first)?;
    let path = dir.join(file_name);
    match path.extension().and_then(|e| e.to_str()) {
        Some(ext) if ext.eq_ignore_ascii_case("png") => {}
        _ => {
            return Err(format!(
                "plot output {} must have a .png extension",
                path.display()
            ))
        }
    }
    ensure_font()?;
    std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;

    let n = first.dims.len();
    if n == 0 {
        return Err("plot_comparison: the runs have no subsystems".into());
    }
    let steps = runs.iter().map(|r| steps_of(r)).max().unwrap_or(0);
    let x_range = 0.0..(steps.max(1) as f64);
    // Switching instants only if all runs share them (same signal).
    let switches = switches_of(first);
    let switches = if runs.iter().all(|r| switches_of(r) == switches) {
        switches
    } else {
        Vec::new()
    };
    let cols = n.min(2);
    let rows = n.div_ceil(cols);
    let to_u32 =
        |v: usize| u32::try_from(v).map_err(|_| "plot_comparison: grid too large".to_string());
    let width = CMP_PANEL_W
        .checked_mul(to_u32(cols)?)
        .ok_or("plot_comparison: grid too large")?;
    let height = CMP_PANEL_H
        .checked_mul(to_u32(rows)?)
        .and_then(|h| h.checked_add(TITLE_H))
        .ok_or("plot_comparison: grid too large")?;

    {
        let root = BitMapBackend::new(&path, (width, height)).into_drawing_area();
        let controllers: Vec<&str> = runs.iter().map(|r| r.controller.as_str()).collect();
        let title = format!("{}: {}", first.spec_name, controllers.join(" vs "));
        let body = draw_title(&root, &title).map_err(|e| draw_err(&path, e))?;
        let cells = body.split_evenly((rows, cols));
        for (i, cell) in cells.iter().enumerate().take(n) {
            let nx = first.dims[i].0;
            let mut lines = Vec::with_capacity(runs.len() * nx);
            for (c, r) in runs.iter().enumerate() {
                for k in 0..nx {
                    lines.push(Line {
                        label: format!("{} x{}", r.controller, k + 1),
                        colour: colour(c),
                        pts: state_points(r, i, k),
                        marker: k,
                    });
                }
            }
            let hlines: Vec<HLine> = bounds
                .get(i)
                .map(|b| {
                    b.x.iter()
                        .flat_map(|&(lo, hi)| [lo, hi])
                        .filter(|y| y.is_finite())
                        .map(|y| HLine {
                            y,
                            colour: BOUND_GREY,
                        })
                        .collect()
                })
                .unwrap_or_default();
            let name = format!("Subsystem {}: states", i + 1);
            draw_panel(cell, &name, "x", &x_range, &lines, &hlines, &switches)
                .map_err(|e| draw_err(&path, e))?;
        }
        root.present().map_err(|e| draw_err(&path, e))?;
    }
    Ok(path)
}

fn check_run(run: &Run) -> Result<(), String> {
    for r in &run.rows {
        let Some(&(nx, nu)) = run.dims.get(r.subsystem) else {
            return Err(format!(
                "run {:?}: row at t = {} names subsystem {} of {}",
                run.controller,
                r.t,
                r.subsystem + 1,
                run.dims.len()
            ));
        };
        if r.x.len() != nx || r.u.len() != nu {
            return Err(format!(
                "run {:?}: row at t = {}, subsystem {}: state/input of length {}/{}, expected {nx}/{nu}",
                run.controller,
                r.t,
                r.subsystem + 1,
                r.x.len(),
                r.u.len()
            ));
        }
    }
    Ok(())
}

fn check_bounds(bounds: &[Bounds], run: &Run) -> Result<(), String> {
    if bounds.is_empty() {
        return Ok(());
    }
    if bounds.len() != run.dims.len() {
        return Err(format!(
            "plot: {} bounds for {} subsystems",
            bounds.len(),
            run.dims.len()
        ));
    }
    for (i, (b, &(nx, nu))) in bounds.iter().zip(&run.dims).enumerate() {
        if b.x.len() != nx || b.u.len() != nu {
            return Err(format!(
                "plot: bounds of subsystem {} have {}/{} state/input entries, expected {nx}/{nu}",
                i + 1,
                b.x.len(),
                b.u.len()
            ));
        }
    }
    Ok(())
}

/// Number of simulated steps: one past the last row's t (0 without rows).
fn steps_of(run: &Run) -> usize {
    run.rows.iter().map(|r| r.t + 1).max().unwrap_or(0)
}

/// (t, x_k(t)) of subsystem i, then (steps, final_x[i][k]) if recorded.
fn state_points(run: &Run, i: usize, k: usize) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = run
        .rows
        .iter()
        .filter(|r| r.subsystem == i)
        .filter_map(|r| r.x.get(k).map(|&v| (r.t as f64, v)))
        .collect();
    if let Some(&v) = run.final_x.get(i).and_then(|x| x.get(k)) {
        pts.push((steps_of(run) as f64, v));
    }
    pts
}

/// u_k of subsystem i as a zero-order hold: (t, u(t)), (t + 1, u(t)).
fn input_points(run: &Run, i: usize, k: usize) -> Vec<(f64, f64)> {
    run.rows
        .iter()
        .filter(|r| r.subsystem == i)
        .filter_map(|r| r.u.get(k).map(|&v| (r.t as f64, v)))
        .flat_map(|(t, v)| [(t, v), (t + 1.0, v)])
        .collect()
}

/// The topology in force at the first row's t, then each instant where the
/// topology changes (taken from the first row at each t), with the name of the
/// topology in force from there on. Only the changes are drawn as lines.
fn switches_of(run: &Run) -> Vec<(f64, String)> {
    let mut out = Vec::new();
    let mut prev: Option<(usize, usize)> = None; // (t, topology)
    for r in &run.rows {
        match prev {
            Some((t, _)) if t == r.t => continue,
            Some((_, top)) if top == r.topology => {}
            _ => out.push((r.t as f64, topology_name(run, r.topology))),
        }
        prev = Some((r.t, r.topology));
    }
    out
}

fn topology_name(run: &Run, k: usize) -> String {
    run.topology_names
        .get(k)
        .cloned()
        .unwrap_or_else(|| format!("topology {}", k + 1))
}

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// White background, centred bold title; returns the area below the title.
fn draw_title<'a>(root: &Area<'a>, title: &str) -> Result<Area<'a>, String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (head, body) = root.split_vertically(TITLE_H);
    let (w, _) = head.dim_in_pixel();
    head.draw(&Text::new(
        title.to_string(),
        ((w / 2) as i32, (TITLE_H / 2) as i32),
        title_font(26).pos(Pos::new(HPos::Center, VPos::Center)),
    ))
    .map_err(|e| e.to_string())?;
    Ok(body)
}

/// y range covering the lines and bounds with a 5% margin.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::Row;

    const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

    fn synthetic_run(controller: &str, gain: f64) -> Run {
        let dims = vec![(2, 1), (2, 1)];
        let mut rows = Vec::new();
        let mut x = vec![vec![1.0, -0.5], vec![-0.8, 0.6]];
        for t in 0..10 {
            for (i, xi) in x.iter_mut().enumerate() {
                let u = -gain * (xi[0] + xi[1]);
                rows.push(Row {
                    t,
                    subsystem: i,
                    topology: usize::from(t >= 5),
                    x: xi.clone(),
                    u: vec![u],
                    x_nominal: Vec::new(),
                    status: crate::record::RowStatus::Optimal,
                    qp_status: crate::record::RowQp::Optimal,
                    iterations: 3,
                    solve_ns: 1000,
                    replanned: false,
                    alarm: 0,
                });
                *xi = vec![0.9 * xi[0] + 0.1 * xi[1], 0.8 * xi[1] + 0.1 * u];
            }
        }
        Run {
            startup: "local".into(),
            controller: controller.into(),
            spec_name: "synthetic".into(),
            topology_names: vec!["ring".into(), "star".into()],
            dims,
            rows,
            final_x: x,
            tick_ns: Vec::new(),
            bus: None,
            stability: None,
        }
    }

    fn bounds() -> Vec<Bounds> {
        (0..2)
            .map(|_| Bounds {
                x: vec![(-1.5, 1.5), (-1.0, f64::INFINITY)],
                u: vec![(-0.5, 0.5)],
            })
            .collect()
    }

    fn temp_dir(tag: &str) -> PathBuf {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        std::env::temp_dir().join(format!(
            "dswmpc-sim-plot-{tag}-{}-{nanos}",
            std::process::id()
        ))
    }

    fn assert_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            bytes.len() > PNG_SIGNATURE.len(),
            "{} is empty",
            path.display()
        );
        assert_eq!(bytes[..8], PNG_SIGNATURE, "{} is not a PNG", path.display());
    }

    #[test]
    fn switches_are_found() {
        let run = synthetic_run("dswmpc", 0.3);
        assert_eq!(
            switches_of(&run),
            vec![(0.0, "ring".to_string()), (5.0, "star".to_string())]
        );
        let pts = state_points(&run, 1, 0);
        assert_eq!(pts.len(), 11);
        assert_eq!(pts[10], (10.0, run.final_x[1][0]));
    }

    #[test]
    fn run_and_comparison_pngs_are_written() {
        let dir = temp_dir("run");
        let a = synthetic_run("dswmpc", 0.3);
        let b = synthetic_run("cswmpc", 0.6);
        let files = plot_run(&a, &bounds(), &dir).expect("plot_run");
        assert_eq!(
            files,
            vec![
                dir.join("states_inputs_subsystem1.png"),
                dir.join("states_inputs_subsystem2.png")
            ]
        );
        for f in &files {
            assert_png(f);
        }
        let cmp =
            plot_comparison(&[&a, &b], &bounds(), &dir, "comparison.png").expect("plot_comparison");
        assert_eq!(cmp, dir.join("comparison.png"));
        assert_png(&cmp);
        // Without bounds too.
        plot_run(&b, &[], &dir.join("no_bounds")).expect("plot_run without bounds");
        assert!(plot_comparison(&[&a], &bounds(), &dir, "x.svg").is_err());
        assert!(plot_run(&a, &bounds()[..1], &dir).is_err());
        if std::env::var_os("DSWMPC_KEEP_PLOTS").is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}
