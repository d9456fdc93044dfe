//! `dswmpc-sim tables`: the paper's Tables 2 and 3 with our figures beside
//! the paper's, as GitHub markdown.
//!
//! Each of `example1.toml` .. `example3.toml` in the examples directory runs
//! as `dswmpc-sim run SPEC --controller all` would with its defaults: 15
//! steps, the spec's x0 and scripted switching signal, else (Example 2) the
//! seeded random admissible signal of `run` (seed 1 unless --seed). A
//! controller that is not applicable to an example, or whose design is
//! infeasible, gets "-" and a footnote with the reason.

use crate::app::{prepare, run_one, AppError, Kind, Prepared, RunOptions, RunSinks};
use crate::output::summarize;
use crate::plant::Plant;
use crate::record::Summary;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Steps of every run: the paper's simulations (and `run`'s default).
pub const STEPS: usize = 15;

/// The number of examples of the paper (files `example1.toml` .. `example3.toml`).
pub const EXAMPLES: usize = 3;

/// The paper's Table 2, "State square errors of DSwMPC for Examples 1-3": per
/// example (rows), Sub1 x1, Sub1 x2, Sub2 x1, ..., Sub4 x2 (from the paper's
/// LaTeX source, label `Table2`).
pub const PAPER_TABLE2: [[f64; 8]; EXAMPLES] = [
    [
        0.5694, 0.9693, 0.8921, 1.2341, 1.3781, 1.1156, 1.2964, 0.8580,
    ],
    [
        0.5574, 0.9470, 0.9124, 1.2493, 1.2198, 1.2752, 1.4370, 0.8346,
    ],
    [
        0.8510, 1.0143, 1.0298, 1.3331, 1.3771, 1.1054, 1.2866, 0.8607,
    ],
];

/// The "Sum" column of the paper's Table 2 (as printed; equal to Table 3's
/// DSwMPC row).
pub const PAPER_TABLE2_SUM: [f64; EXAMPLES] = [8.3129, 8.4326, 8.8579];

/// The paper's Table 3, "Sum state square errors of CSwMPC, DeSwMPC and
/// DSwMPC on Examples 1-3" (label `Table3`), in its row order; `None` is the
/// paper's "-" (CSwMPC not applicable, DeSwMPC without feasible control
/// actions).
pub const PAPER_TABLE3: [(Kind, [Option<f64>; EXAMPLES]); 3] = [
    (Kind::Cswmpc, [Some(8.1124), None, None]),
    (Kind::Deswmpc, [Some(8.2829), Some(8.5480), None]),
    (Kind::Dswmpc, [Some(8.3129), Some(8.4326), Some(8.8579)]),
];

/// Subsystems and states per subsystem of the paper's examples (Table 2's columns).
const PAPER_DIMS: [usize; 4] = [2, 2, 2, 2];

/// Reasons longer than this (characters) are cut in the footnotes.
const REASON_MAX: usize = 220;

/// Options of `tables`.
#[derive(Debug, Clone)]
pub struct TablesOptions {
    /// The directory holding `example1.toml` .. `example3.toml`.
    pub examples: PathBuf,
    /// Run the nodes' kernels in f64 (default f32, as on the target).
    pub f64: bool,
    /// Seed of the random switching signal of a spec without a scripted one.
    pub seed: u64,
    /// Also write the markdown here (atomically).
    pub out: Option<PathBuf>,
    /// Progress on stderr (the design's bars, one line per run).
    pub progress: bool,
}

/// One controller on one example: its summary, or why it did not run.
#[derive(Debug, Clone)]
pub enum Outcome {
    Ran(Box<Summary>),
    Unavailable(String),
}

/// The runs of one example.
#[derive(Debug, Clone)]
pub struct ExampleRuns {
    /// 1-based example number.
    pub number: usize,
    pub spec_name: String,
    /// The switching signal is the seeded random one (the spec scripts none):
    /// its (t, topology name) switches.
    pub random_signal: Option<Vec<(usize, String)>>,
    /// Per controller, in [`Kind::ALL`] order.
    pub outcomes: Vec<(Kind, Outcome)>,
    /// The clairvoyant lower bound of the SSE on the same x0 and signal
    /// ([`crate::bound::clairvoyant_sse`]), or why it could not be computed.
    pub bound: Result<f64, String>,
    /// The SSE of the trajectory that minimizes the spec's own cost (Q, R)
    /// with the switching known ([`crate::bound::Cost::Spec`]).
    pub cost_optimum: Result<f64, String>,
}

impl ExampleRuns {
    pub fn outcome(&self, kind: Kind) -> Option<&Outcome> {
        self.outcomes
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, o)| o)
    }
}

/// `dswmpc-sim tables`: run the three examples, return the markdown (and
/// write it to `out` if given).
pub fn tables_command(o: &TablesOptions) -> Result<String, AppError> {
    if let Some(out) = &o.out {
        check_out(out)?;
    }
    let runs = run_examples(o)?;
    let text = render(&runs, o);
    if let Some(out) = &o.out {
        write_atomic(out, &text)?;
    }
    Ok(text)
}

/// The spec file of example `n` (1-based).
pub fn example_path(dir: &Path, n: usize) -> PathBuf {
    dir.join(format!("example{n}.toml"))
}

/// Design each example and run the three controllers on it.
pub fn run_examples(o: &TablesOptions) -> Result<Vec<ExampleRuns>, AppError> {
    (1..=EXAMPLES)
        .map(|n| {
            let spec = example_path(&o.examples, n);
            if !spec.is_file() {
                return Err(AppError::input(format!(
                    "{}: no such file (`tables` needs example1.toml .. example{EXAMPLES}.toml in {})",
                    spec.display(),
                    o.examples.display()
                )));
            }
            let ro = RunOptions {
                spec,
                controllers: Kind::ALL.to_vec(),
                switching: None,
                x0: None,
                steps: STEPS,
                seed: o.seed,
                f64: o.f64,
                dump_qp: None,
                candump: None,
                // never written: `tables` only reads the runs' summaries
                out: std::env::temp_dir().join("dswmpc-sim-tables-unused"),
                plots: false,
                progress: o.progress,
                bus: None,
                tables: None,
            };
            let p = prepare(&ro)?;
            Ok(run_example(n, &p, o))
        })
        .collect()
}

fn run_example(number: usize, p: &Prepared, o: &TablesOptions) -> ExampleRuns {
    let plant = Plant::new(&p.spec);
    let outcomes = Kind::ALL
        .iter()
        .map(|&kind| {
            if o.progress {
                eprintln!("tables: example {number}: {}", kind.name());
            }
            let outcome = match run_one(p, kind, o.f64, RunSinks::default()) {
                Ok((run, bound)) => Outcome::Ran(Box::new(summarize(&run, &plant, bound))),
                Err(e) => Outcome::Unavailable(e),
            };
            (kind, outcome)
        })
        .collect();
    let random_signal = p.spec.switching.is_none().then(|| {
        p.signal
            .switches()
            .into_iter()
            .map(|(t, top)| (t, p.spec.topologies[top].name.clone()))
            .collect()
    });
    let bound = crate::bound::clairvoyant_sse(&p.spec, &p.signal, &p.x0, STEPS)
        .map_err(|e| format!("the bound's QP failed ({e:?})"));
    let cost_optimum = crate::bound::optimal_sse(
        &p.spec,
        &p.signal,
        &p.x0,
        STEPS,
        crate::bound::Cost::Spec { tail: COST_TAIL },
    )
    .map_err(|e| format!("the cost optimum's QP failed ({e:?})"));
    ExampleRuns {
        number,
        spec_name: p.spec.name.clone(),
        random_signal,
        outcomes,
        bound,
        cost_optimum,
    }
}

/// Steps past the run over which the spec-cost optimum is computed (the
/// last topology held), standing for the infinite horizon: the state is at
/// the origin to 1e-9 well before.
const COST_TAIL: usize = 40;

/// The paper's name of a controller.
pub fn method_name(kind: Kind) -> &'static str {
    match kind {
        Kind::Dswmpc => "DSwMPC",
        Kind::Cswmpc => "CSwMPC",
        Kind::Deswmpc => "DeSwMPC",
    }
}

/// The footnotes: distinct shortened reasons, each with the cells it explains.
struct Footnotes {
    notes: Vec<(String, Vec<(Kind, usize)>)>,
}

impl Footnotes {
    /// The footnote number (1-based) of `reason`, recording the cell.
    fn mark(&mut self, kind: Kind, example: usize, reason: &str) -> usize {
        let short = short_reason(reason);
        let i = match self.notes.iter().position(|(r, _)| *r == short) {
            Some(i) => i,
            None => {
                self.notes.push((short, Vec::new()));
                self.notes.len() - 1
            }
        };
        let cells = &mut self.notes[i].1;
        if !cells.contains(&(kind, example)) {
            cells.push((kind, example));
        }
        i + 1
    }
}

/// The markdown of both tables and their notes.
pub fn render(runs: &[ExampleRuns], o: &TablesOptions) -> String {
    let mut notes = Footnotes { notes: Vec::new() };
    // Table 3 first into its own buffer, so footnote numbers follow the order
    // of the cells of Table 3 (Table 2's DSwMPC cells reuse them)
    let table3 = table3(runs, &mut notes);
    let table2 = table2(runs, &mut notes);
    let mut s = String::new();
    s.push_str("### Table 2: State square errors of DSwMPC for Examples 1-3\n\n");
    s.push_str(&table2);
    s.push('\n');
    s.push_str(
        "### Table 3: Sum state square errors of CSwMPC, DeSwMPC and DSwMPC on Examples 1-3\n\n",
    );
    s.push_str(&table3);
    s.push('\n');
    s.push_str(&notes_text(runs, o, &notes));
    s
}

fn table2(runs: &[ExampleRuns], notes: &mut Footnotes) -> String {
    // columns: the paper's layout, widened if a spec has more subsystems or states
    let mut dims: Vec<usize> = PAPER_DIMS.to_vec();
    for r in runs {
        if let Some(Outcome::Ran(s)) = r.outcome(Kind::Dswmpc) {
            for (i, p) in s.sse.per_state.iter().enumerate() {
                if i < dims.len() {
                    dims[i] = dims[i].max(p.len());
                } else {
                    dims.push(p.len());
                }
            }
        }
    }
    let mut head = vec!["Example".to_string(), "".to_string()];
    for (i, &nx) in dims.iter().enumerate() {
        head.extend((1..=nx).map(|k| format!("Sub{} x{k}", i + 1)));
    }
    head.push("Sum".into());
    let ncols = head.len();
    let mut s = row(&head);
    let mut align = vec![":--".to_string(), ":--".to_string()];
    align.extend(std::iter::repeat_n("--:".to_string(), ncols - 2));
    s.push_str(&row(&align));
    for r in runs {
        let label = format!("Example {}", r.number);
        let mut ours = vec![label.clone(), "ours".into()];
        match r.outcome(Kind::Dswmpc) {
            Some(Outcome::Ran(sum)) => {
                for (i, &nx) in dims.iter().enumerate() {
                    for k in 0..nx {
                        ours.push(
                            sum.sse
                                .per_state
                                .get(i)
                                .and_then(|p| p.get(k))
                                .map(|v| format!("{v:.4}"))
                                .unwrap_or_default(),
                        );
                    }
                }
                ours.push(format!("**{:.4}**", sum.sse.total));
            }
            Some(Outcome::Unavailable(e)) => {
                let m = notes.mark(Kind::Dswmpc, r.number, e);
                ours.extend(std::iter::repeat_n(format!("- [{m}]"), ncols - 2));
            }
            None => ours.extend(std::iter::repeat_n(String::new(), ncols - 2)),
        }
        s.push_str(&row(&ours));
        let mut paper = vec![label, "paper".into()];
        match PAPER_TABLE2.get(r.number - 1) {
            Some(values) => {
                let mut it = values.iter();
                for (i, &nx) in dims.iter().enumerate() {
                    for k in 0..nx {
                        let v = (i < PAPER_DIMS.len() && k < PAPER_DIMS[i])
                            .then(|| it.next())
                            .flatten();
                        paper.push(v.map(|v| format!("{v:.4}")).unwrap_or_default());
                    }
                }
                paper.push(format!("**{:.4}**", PAPER_TABLE2_SUM[r.number - 1]));
            }
            None => paper.extend(std::iter::repeat_n(String::new(), ncols - 2)),
        }
        s.push_str(&row(&paper));
    }
    s
}

fn table3(runs: &[ExampleRuns], notes: &mut Footnotes) -> String {
    let mut head = vec!["Method".to_string()];
    for r in runs {
        head.push(format!("Example {} (ours)", r.number));
        head.push(format!("Example {} (paper)", r.number));
    }
    let mut s = row(&head);
    let mut align = vec![":--".to_string()];
    align.extend(std::iter::repeat_n("--:".to_string(), head.len() - 1));
    s.push_str(&row(&align));
    for (kind, paper) in PAPER_TABLE3 {
        let mut cells = vec![method_name(kind).to_string()];
        for r in runs {
            cells.push(match r.outcome(kind) {
                Some(Outcome::Ran(sum)) if sum.startup == "local" => format!(
                    "cannot start [{}]",
                    notes.mark(
                        kind,
                        r.number,
                        &format!(
                            "no start-up plan exists from the spec's x0 (it lies outside the set the method can start from); with each node starting alone the run had {} fallbacks, {} violations and SSE {:.4}",
                            sum.fallbacks, sum.violations, sum.sse.total
                        )
                    )
                ),
                Some(Outcome::Ran(sum)) => ours_cell(sum, r.bound.as_ref().ok().copied()),
                Some(Outcome::Unavailable(e)) => {
                    format!("- [{}]", notes.mark(kind, r.number, e))
                }
                None => String::new(),
            });
            cells.push(
                paper
                    .get(r.number - 1)
                    .copied()
                    .flatten()
                    .map_or("-".into(), |v| format!("{v:.4}")),
            );
        }
        s.push_str(&row(&cells));
    }
    let mut cells = vec!["clairvoyant bound".to_string()];
    for r in runs {
        cells.push(match &r.bound {
            Ok(b) => format!("{b:.4}"),
            Err(e) => e.clone(),
        });
        cells.push("-".into());
    }
    s.push_str(&row(&cells));
    let mut cells = vec!["spec-cost optimum".to_string()];
    for r in runs {
        cells.push(match &r.cost_optimum {
            Ok(b) => format!("{b:.4}"),
            Err(e) => e.clone(),
        });
        cells.push("-".into());
    }
    s.push_str(&row(&cells));
    s
}

/// "9.0683 (1.046 x bound; 0 viol., 0 fb., coordinated start)": the SSE, its
/// ratio to the clairvoyant bound, violations, fallbacks, and for the nodes
/// the start-up mode.
fn ours_cell(s: &Summary, bound: Option<f64>) -> String {
    let start = if s.startup == "none" {
        String::new()
    } else {
        format!(", {} start", s.startup)
    };
    let ratio = bound.filter(|b| *b > 0.0).map_or(String::new(), |b| {
        format!("{:.3} x bound; ", s.sse.total / b)
    });
    format!(
        "{:.4} ({ratio}{} viol., {} fb.{start})",
        s.sse.total, s.violations, s.fallbacks
    )
}

fn notes_text(runs: &[ExampleRuns], o: &TablesOptions, notes: &Footnotes) -> String {
    let mut s = String::new();
    let precision = if o.f64 { "f64" } else { "f32" };
    let _ = writeln!(
        s,
        "Ours: `dswmpc-sim tables{}` — each example designed from its spec in `{}` and run as \
         `dswmpc-sim run SPEC --controller all` does by default: {STEPS} steps, the spec's x0 \
         and switching signal, node kernels in {precision}. Square error = sum over t = 0..{} \
         of x(t)^2, per state (Table 2) and in total (Sum, Table 3).",
        if o.seed == 1 {
            String::new()
        } else {
            format!(" --seed {}", o.seed)
        },
        o.examples.display(),
        STEPS - 1,
    );
    for r in runs {
        if let Some(sw) = &r.random_signal {
            let list: Vec<String> = sw
                .iter()
                .map(|(t, n)| format!("`{n}` from t = {t}"))
                .collect();
            let _ = writeln!(
                s,
                "\nExample {} (`{}`) scripts no switching signal (the paper gives none): it runs \
                 under the seeded random admissible signal of `dswmpc-sim run` with seed {} \
                 (`--seed`): {}.",
                r.number,
                r.spec_name,
                o.seed,
                list.join(", ")
            );
        }
    }
    let _ = writeln!(
        s,
        "\nviol.: subsystem-steps with a state or input outside its constraint set; fb.: steps \
         that applied a fallback instead of a fresh QP solution; start: how the nodes got their \
         first references (coordinated: the host's start-up plan; a method for which the host finds \
         no plan from x0 reads \"cannot start\"). CSwMPC needs no start-up. Clairvoyant bound: \
         the smallest SSE of any input sequence in U that keeps x in X, with the whole switching \
         signal known in advance and no input cost (one QP over the run, x(0) counted); \
         \"x bound\" is each SSE divided by it. Spec-cost optimum: the SSE of the trajectory \
         that minimizes the spec's own cost (sum of x'Qx + u'Ru, over the run and 40 more steps \
         in the last topology) with the switching known, x in X, u in U: what an MPC with these \
         weights approximates (not a bound). In the paper, \"-\" is \
         CSwMPC not applicable (next topology unknown) and DeSwMPC without feasible control \
         actions."
    );
    for (i, (reason, cells)) in notes.notes.iter().enumerate() {
        let mut by_kind: Vec<(Kind, Vec<usize>)> = Vec::new();
        for &(k, e) in cells {
            match by_kind.iter_mut().find(|(kk, _)| *kk == k) {
                Some((_, es)) => es.push(e),
                None => by_kind.push((k, vec![e])),
            }
        }
        let who: Vec<String> = by_kind
            .iter()
            .map(|(k, es)| {
                let es: Vec<String> = es.iter().map(|e| e.to_string()).collect();
                let word = if es.len() == 1 { "Example" } else { "Examples" };
                format!("{} on {word} {}", method_name(*k), es.join(" and "))
            })
            .collect();
        let _ = writeln!(s, "\n[{}] {}: {reason}", i + 1, who.join("; "));
    }
    s
}

/// The core of a run_one error: the innermost design reason, closing
/// parentheses left open by the cut dropped, cut to [`REASON_MAX`]
/// characters, `|` escaped for the table.
pub fn short_reason(e: &str) -> String {
    const KEY: &str = "design infeasible: ";
    let tail = e.rfind(KEY).map_or(e, |i| &e[i + KEY.len()..]).trim();
    let mut s = tail.to_string();
    while s.ends_with(')') && s.matches(')').count() > s.matches('(').count() {
        s.pop();
    }
    if s.chars().count() > REASON_MAX {
        s = s.chars().take(REASON_MAX - 1).collect::<String>() + "…";
    }
    s.replace('|', "\\|").replace('\n', " ")
}

fn row(cells: &[String]) -> String {
    let cells: Vec<String> = cells.iter().map(|c| c.replace('|', "\\|")).collect();
    format!("| {} |\n", cells.join(" | "))
}

/// Fail early (before the runs) on an output path that cannot be written:
/// a directory, or a file in a directory that does not exist.
fn check_out(out: &Path) -> Result<(), AppError> {
    if out.is_dir() {
        return Err(AppError::io(format!(
            "{}: is a directory (--out takes a file, e.g. tables.md)",
            out.display()
        )));
    }
    let parent = parent_of(out);
    if !parent.is_dir() {
        return Err(AppError::io(format!(
            "{}: directory {} does not exist",
            out.display(),
            parent.display()
        )));
    }
    Ok(())
}

fn parent_of(p: &Path) -> &Path {
    p.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Write `text` to `out` through a temporary file in the same directory,
/// renamed into place; on error the temporary file is removed and `out` is
/// left as it was.
pub fn write_atomic(out: &Path, text: &str) -> Result<(), AppError> {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .ok_or_else(|| AppError::io(format!("{}: not a file name", out.display())))?;
    let tmp = parent_of(out).join(format!(".{name}.partial-{}", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, out)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        AppError::io(format!("{}: {e}", out.display()))
    })
}
