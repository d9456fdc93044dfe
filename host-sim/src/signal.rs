//! The switching signal sigma(t) of a simulation: the topology in force at each
//! step t = 0..steps. Scripted (the spec's `switching`, or a CSV file `t,mode`) or
//! random; every one is admissible by [`Spec::check_schedule`] (paper Eqs. 24-25:
//! dwell time and the mode graph).

use crate::inputs::{parse_table, InputError};
use dswmpc_codegen::spec::{ScheduleError, Spec};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use std::path::Path;

/// The header of a switching-signal file.
pub const CSV_HEADER: [&str; 2] = ["t", "mode"];

/// Per step once the dwell time is over, the probability that [`Signal::random`]
/// switches: a topology holds for d + G steps, G geometric on {0, 1, ...} with
/// mean (1 - p) / p = 1 step.
pub const SWITCH_PROBABILITY: f64 = 0.5;

/// The topology index (0-based, into `spec.topologies`) in force at each step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Signal {
    topology: Vec<usize>,
}

impl Signal {
    /// The signal of a schedule of (step t, topology) pairs, each topology in force
    /// from step t on, over `steps` steps (switches at t >= steps fall outside).
    /// The schedule must be admissible ([`Spec::check_schedule`]).
    pub fn from_schedule(
        spec: &Spec,
        switches: &[(usize, usize)],
        steps: usize,
    ) -> Result<Signal, ScheduleError> {
        spec.check_schedule(switches)?;
        let mut topology = Vec::with_capacity(steps);
        for (k, &(t, top)) in switches.iter().enumerate() {
            let end = switches
                .get(k + 1)
                .map_or(steps, |&(next, _)| next.min(steps));
            topology.extend(std::iter::repeat_n(top, end.saturating_sub(t)));
        }
        Ok(Signal { topology })
    }

    /// The signal with these topology indices per step, unchecked: it may
    /// switch inside the dwell time or along a transition the mode graph does
    /// not allow (for fault injection and tests of the nodes' alarms; the
    /// guarantees hold only for admissible signals).
    pub fn from_indices(topology: Vec<usize>) -> Signal {
        Signal { topology }
    }

    /// The spec's own scripted signal (its `switching` field) over `steps` steps,
    /// if it has one.
    pub fn from_spec(spec: &Spec, steps: usize) -> Result<Option<Signal>, ScheduleError> {
        spec.switching
            .as_deref()
            .map(|s| Signal::from_schedule(spec, s, steps))
            .transpose()
    }

    /// A random admissible signal over `steps` steps, the same for the same seed:
    /// it starts in `start` (a topology index; uniform if None), holds each
    /// topology for at least the dwell time d, then switches with probability
    /// [`SWITCH_PROBABILITY`] at each step to a successor in the mode graph chosen
    /// uniformly. A topology without a successor holds to the end.
    ///
    /// # Panics
    /// If `start` is not a topology index of the spec.
    pub fn random(spec: &Spec, steps: usize, seed: u64, start: Option<usize>) -> Signal {
        Signal::random_with(spec, steps, seed, start, SWITCH_PROBABILITY)
    }

    /// [`Signal::random`] with the per-step switch probability `p` (in (0, 1]) past
    /// the dwell time: p = 1 switches as often as the dwell time allows.
    ///
    /// # Panics
    /// If `start` is not a topology index of the spec, or p is not in (0, 1].
    pub fn random_with(
        spec: &Spec,
        steps: usize,
        seed: u64,
        start: Option<usize>,
        p: f64,
    ) -> Signal {
        let n = spec.topologies.len();
        assert!(
            p > 0.0 && p <= 1.0,
            "switch probability {p} is not in (0, 1]"
        );
        assert!(n > 0, "the spec has no topology");
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut current = match start {
            Some(s) => {
                assert!(
                    s < n,
                    "start topology {s} is out of range (the spec has {n})"
                );
                s
            }
            None => rng.random_range(0..n),
        };
        let mut held = 0;
        let mut topology = Vec::with_capacity(steps);
        for _ in 0..steps {
            topology.push(current);
            held += 1;
            if held >= spec.dwell_time && rng.random_bool(p) {
                let next: Vec<usize> = (0..n)
                    .filter(|&j| spec.transitions.allows(current, j))
                    .collect();
                if !next.is_empty() {
                    current = next[rng.random_range(0..next.len())];
                    held = 0;
                }
            }
        }
        Signal { topology }
    }

    /// Read a switching signal over `steps` steps from a CSV file with the header
    /// `t,mode`: each row puts the topology `mode` (a name of the spec's
    /// topologies) in force from step `t` on. Lines starting with `#` are comments.
    /// The rows must make an admissible schedule ([`Spec::check_schedule`]); an
    /// error names the file, line and column.
    pub fn read_csv(path: &Path, spec: &Spec, steps: usize) -> Result<Signal, InputError> {
        let file = path.display().to_string();
        let text = std::fs::read(path).map_err(|e| {
            InputError::new(&file, None, None, format!("cannot read the file: {e}"))
        })?;
        Signal::parse_csv(&text, &file, spec, steps)
    }

    /// [`Signal::read_csv`] on the text of a file; `file` names it in messages.
    pub fn parse_csv(
        text: &[u8],
        file: &str,
        spec: &Spec,
        steps: usize,
    ) -> Result<Signal, InputError> {
        let table = parse_table(text, file, &CSV_HEADER)?;
        let mut switches = Vec::with_capacity(table.rows.len());
        let mut lines = Vec::with_capacity(table.rows.len());
        for (line, r) in &table.rows {
            let err = |field: &str, message: String| {
                Err(InputError::new(file, Some(*line), Some(field), message))
            };
            let t = r.get(0).unwrap_or("");
            let mode = r.get(1).unwrap_or("");
            if t.is_empty() {
                return err(
                    "t",
                    "missing (the step from which `mode` is in force)".into(),
                );
            }
            let Ok(t) = t.parse::<usize>() else {
                return err("t", format!("`{t}` is not a step (an integer 0, 1, ...)"));
            };
            if mode.is_empty() {
                return err("mode", "missing (a topology name of the spec)".into());
            }
            let Some(top) = spec.topology_index(mode) else {
                return err(
                    "mode",
                    format!("unknown topology `{mode}`; {}", spec.topology_names_hint()),
                );
            };
            switches.push((t, top));
            lines.push(*line);
        }
        if switches.is_empty() {
            return Err(InputError::new(
                file,
                Some(2),
                Some("t"),
                "no rows after the header: the first row must be at t = 0",
            ));
        }
        Signal::from_schedule(spec, &switches, steps).map_err(|e| {
            let field = if e.rule.is_about_time() { "t" } else { "mode" };
            InputError::new(file, Some(lines[e.index]), Some(field), e.message)
        })
    }

    /// Write the signal as a CSV file `t,mode` (one row per switch, the form
    /// [`Signal::read_csv`] reads), with the spec's topology names.
    pub fn write_csv(&self, path: &Path, spec: &Spec) -> Result<(), InputError> {
        let file = path.display().to_string();
        std::fs::write(path, self.to_csv(spec))
            .map_err(|e| InputError::new(&file, None, None, format!("cannot write the file: {e}")))
    }

    /// The text of [`Signal::write_csv`].
    pub fn to_csv(&self, spec: &Spec) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let row = |w: &mut csv::Writer<Vec<u8>>, r: &[&str]| {
            w.write_record(r)
                .expect("writing CSV to memory cannot fail")
        };
        row(&mut w, &CSV_HEADER);
        for (t, top) in self.switches() {
            row(&mut w, &[&t.to_string(), &spec.topologies[top].name]);
        }
        let bytes = w.into_inner().expect("flushing CSV to memory cannot fail");
        String::from_utf8(bytes).expect("the CSV of UTF-8 names is UTF-8")
    }

    /// The (step t, topology) pairs at which the topology changes, the first at
    /// t = 0 (none for an empty signal).
    pub fn switches(&self) -> Vec<(usize, usize)> {
        let mut out: Vec<(usize, usize)> = Vec::new();
        for (t, &top) in self.topology.iter().enumerate() {
            if out.last().is_none_or(|&(_, prev)| prev != top) {
                out.push((t, top));
            }
        }
        out
    }

    /// The topology index in force at step t.
    ///
    /// # Panics
    /// If t is not below [`Signal::len`].
    pub fn at(&self, t: usize) -> usize {
        self.topology[t]
    }

    /// The topology index at every step.
    pub fn as_slice(&self) -> &[usize] {
        &self.topology
    }

    /// The number of steps.
    pub fn len(&self) -> usize {
        self.topology.len()
    }

    pub fn is_empty(&self) -> bool {
        self.topology.is_empty()
    }
}
