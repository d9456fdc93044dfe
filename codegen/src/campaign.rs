//! The design campaign on generated plants (`dswmpc-codegen campaign`): for
//! every state dimension of a range and every seed, a random plant
//! ([`crate::spec::generate::random_spec`]) is designed and verified under a
//! time budget; the table says how many designed, how many were found
//! infeasible (and why), and the time per subsystem and the QP rows against nx.

use crate::design::{Budgeted, NoProgress, Progress};
use crate::error::DesignError;
use crate::spec::generate::{random_spec, RandomPlant};
use crate::spec::parse_spec;
use std::fmt::Write;
use std::time::{Duration, Instant};

/// What the campaign runs.
#[derive(Debug, Clone)]
pub struct CampaignSettings {
    /// State dimensions, each plant's subsystems all of one.
    pub nx: (usize, usize),
    /// Input dimensions drawn per subsystem.
    pub nu: (usize, usize),
    pub subsystems: usize,
    /// Seeds 1..=seeds per dimension.
    pub seeds: u64,
    /// Budget per plant.
    pub max_seconds: f64,
    /// Unknown next topology (every combination of the ring neighbours).
    pub unknown: bool,
}

impl Default for CampaignSettings {
    fn default() -> Self {
        CampaignSettings {
            nx: (2, 6),
            nu: (1, 3),
            subsystems: 3,
            seeds: 5,
            max_seconds: 300.0,
            unknown: false,
        }
    }
}

/// The outcome of one plant.
#[derive(Debug, Clone)]
pub struct PlantOutcome {
    pub nx: usize,
    pub seed: u64,
    pub seconds: f64,
    /// Seconds of the steps that run once per subsystem (tubes, terminal
    /// sets, the sampled iteration bound, the checks), summed over the plant.
    pub local_seconds: f64,
    /// What the plant's design came to, or the error.
    pub result: Result<Sizes, DesignError>,
}

/// Design every plant of the campaign; `log` gets one line per plant.
pub fn run_campaign(set: &CampaignSettings, log: &mut dyn FnMut(&str)) -> Vec<PlantOutcome> {
    let mut out = Vec::new();
    for nx in set.nx.0..=set.nx.1 {
        for seed in 1..=set.seeds {
            let shape = RandomPlant {
                seed,
                subsystems: set.subsystems,
                nx: (nx, nx),
                nu: (set.nu.0.min(nx), set.nu.1.min(nx)),
                next_known: !set.unknown,
                ..Default::default()
            };
            let text = random_spec(&shape);
            let name = format!("nx={nx} seed={seed}");
            let (result, seconds, local_seconds) = design_one(&text, &name, set.max_seconds);
            log(&match &result {
                Ok(z) => format!(
                    "{name}: designed in {seconds:.1} s ({:.1} s per subsystem, of which {:.1} s in its own steps), QP rows {}, tube rows {}, jump factor {:.2}, P-norm contraction {:.4}",
                    seconds / set.subsystems as f64,
                    local_seconds / set.subsystems as f64,
                    z.qp_rows,
                    z.tube_rows,
                    z.jump_factor,
                    z.contraction
                ),
                Err(e) => format!("{name}: {} after {seconds:.1} s: {e}", kind(e)),
            });
            out.push(PlantOutcome {
                nx,
                seed,
                seconds,
                local_seconds,
                result,
            });
        }
    }
    out
}

/// What a campaign keeps of a designed plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sizes {
    /// Largest QP rows, tube rows and template excess of any mode.
    pub qp_rows: usize,
    pub tube_rows: usize,
    pub template_excess: f64,
    /// The stability figures (`verify::stability`): mu, by which a switch
    /// may multiply the summed plan cost, and lambda_F, the P-norm
    /// contraction of the collective loops (checked < 1 by `verify`).
    pub jump_factor: f64,
    pub contraction: f64,
}

/// Design and verify the spec `text` (named `name` in messages) under a
/// budget of `max_seconds` in all (and the default per phase): the result,
/// the seconds in all and in the per-subsystem steps.
pub fn design_one(
    text: &str,
    name: &str,
    max_seconds: f64,
) -> (Result<Sizes, DesignError>, f64, f64) {
    let t0 = Instant::now();
    let budget = Budgeted::new(&NoProgress, Duration::from_secs_f64(max_seconds));
    let result = parse_spec(text, name)
        .map_err(DesignError::from)
        .and_then(|spec| {
            let p: &dyn Progress = &budget;
            crate::pipeline::design_and_verify(&spec, p).map(|v| {
                let d = &v.design;
                let rows = d.qp_rows();
                let tube = d
                    .subsystems
                    .iter()
                    .flat_map(|s| s.modes.iter().map(|m| m.z.len()))
                    .max()
                    .unwrap_or(0);
                let excess = d
                    .subsystems
                    .iter()
                    .flat_map(|s| s.modes.iter())
                    .map(|m| match m.z_form {
                        crate::design::tube::TubeForm::Template { excess, .. } => excess,
                        crate::design::tube::TubeForm::Exact { .. } => 0.0,
                    })
                    .fold(0.0, f64::max);
                let st = crate::verify::stability::figures(d);
                Sizes {
                    qp_rows: rows,
                    tube_rows: tube,
                    template_excess: excess,
                    jump_factor: st.jump_factor,
                    contraction: st.contraction,
                }
            })
        });
    let local_seconds: f64 = budget
        .spent()
        .iter()
        .filter(|(p, _)| is_local(p))
        .map(|(_, t)| t)
        .sum();
    (result, t0.elapsed().as_secs_f64(), local_seconds)
}

/// Plant `seed` of the family users bring: 3 to 5 subsystems on a ring,
/// each with 2 to 4 states and 1 to 2 inputs, state and input couplings,
/// the next topology known for odd seeds and unknown for even ones.
pub fn user_plant(seed: u64) -> RandomPlant {
    RandomPlant {
        seed,
        subsystems: 3 + (seed % 3) as usize,
        nx: (2, 4),
        nu: (1, 2),
        next_known: seed % 2 == 1,
        ..Default::default()
    }
}

/// The outcome of one plant of [`user_plant`]'s family.
#[derive(Debug)]
pub struct UserOutcome {
    pub seed: u64,
    pub subsystems: usize,
    pub next_known: bool,
    pub seconds: f64,
    pub result: Result<Sizes, DesignError>,
}

/// Design plants `seeds` of the users' family, `max_seconds` each.
pub fn run_users(
    seeds: std::ops::RangeInclusive<u64>,
    max_seconds: f64,
    log: &mut dyn FnMut(&str),
) -> Vec<UserOutcome> {
    seeds
        .map(|seed| {
            let shape = user_plant(seed);
            let name = format!("users' plant {seed}");
            let (result, seconds, _) = design_one(&random_spec(&shape), &name, max_seconds);
            log(&match &result {
                Ok(z) => format!(
                    "{name}: designed and verified in {seconds:.1} s, QP rows {}, jump factor {:.2}, P-norm contraction {:.4}",
                    z.qp_rows, z.jump_factor, z.contraction
                ),
                Err(e) => format!("{name}: {} after {seconds:.1} s: {e}", kind(e)),
            });
            UserOutcome {
                seed,
                subsystems: shape.subsystems,
                next_known: shape.next_known,
                seconds,
                result,
            }
        })
        .collect()
}

/// The users' family's counts as a markdown table: designed, refused (with
/// the set at fault), over budget, other errors, and the seconds.
pub fn users_table(outcomes: &[UserOutcome]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| plants | designed and verified | refused (set at fault) | over budget | other errors | seconds, median / max | jump factor mu, median / max | P-norm contraction, max |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    let designed = outcomes.iter().filter(|o| o.result.is_ok()).count();
    let mut refused: Vec<String> = outcomes
        .iter()
        .filter_map(|o| match &o.result {
            Err(e @ DesignError::Infeasible { .. }) => Some(reason(e)),
            _ => None,
        })
        .collect();
    refused.sort();
    let over = outcomes
        .iter()
        .filter(|o| matches!(o.result, Err(DesignError::Budget { .. })))
        .count();
    let other = outcomes.len() - designed - refused.len() - over;
    let mut t: Vec<f64> = outcomes.iter().map(|o| o.seconds).collect();
    t.sort_by(f64::total_cmp);
    let med = t.get(t.len() / 2).copied().unwrap_or(0.0);
    let max = t.last().copied().unwrap_or(0.0);
    let mut mu: Vec<f64> = outcomes
        .iter()
        .filter_map(|o| o.result.as_ref().ok().map(|z| z.jump_factor))
        .collect();
    mu.sort_by(f64::total_cmp);
    let contraction = outcomes
        .iter()
        .filter_map(|o| o.result.as_ref().ok().map(|z| z.contraction))
        .fold(0.0, f64::max);
    let _ = writeln!(
        s,
        "| {} | {designed} | {} ({}) | {over} | {other} | {med:.1} / {max:.1} | {:.1} / {:.1} | {contraction:.4} |",
        outcomes.len(),
        refused.len(),
        refused.join(", "),
        mu.get(mu.len() / 2).copied().unwrap_or(0.0),
        mu.last().copied().unwrap_or(0.0),
    );
    s
}

/// The steps that run once per subsystem (their time grows with the
/// subsystem's size); the others (gains and the SDP, start shares, the
/// baselines) are plant-wide.
fn is_local(step: &str) -> bool {
    ["tubes", "terminal sets", "QP iteration", "verification"]
        .iter()
        .any(|p| step.starts_with(p))
}

/// "infeasible", "over budget" or "error".
fn kind(e: &DesignError) -> &'static str {
    match e {
        DesignError::Infeasible { .. } => "infeasible",
        DesignError::Budget { .. } => "over budget",
        _ => "error",
    }
}

/// The reason class of an infeasible design: its set (for example "E" for
/// the small-gain condition, "Xf", "T").
fn reason(e: &DesignError) -> String {
    match e {
        DesignError::Infeasible { set, .. } => set.to_string(),
        DesignError::Budget { phase, .. } => format!("budget in {phase}"),
        other => other.to_string(),
    }
}

/// The campaign's table (markdown), one row per state dimension.
pub fn table(set: &CampaignSettings, outcomes: &[PlantOutcome]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| nx | plants | designed | infeasible (set at fault) | over budget | per subsystem: own steps, median / max (s) | per subsystem: plant total / subsystems, median / max (s) | QP rows, max | tube rows, max | template excess, max | jump factor mu, max | P-norm contraction, max |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for nx in set.nx.0..=set.nx.1 {
        let rows: Vec<&PlantOutcome> = outcomes.iter().filter(|o| o.nx == nx).collect();
        let ok: Vec<&PlantOutcome> = rows.iter().copied().filter(|o| o.result.is_ok()).collect();
        let mut infeasible: Vec<String> = Vec::new();
        let mut budget = 0;
        for o in &rows {
            match &o.result {
                Err(DesignError::Budget { .. }) => budget += 1,
                Err(e) => infeasible.push(reason(e)),
                Ok(_) => {}
            }
        }
        infeasible.sort();
        let mut counted: Vec<(String, usize)> = Vec::new();
        for r in infeasible {
            match counted.iter_mut().find(|(x, _)| *x == r) {
                Some(c) => c.1 += 1,
                None => counted.push((r, 1)),
            }
        }
        let inf_cell = if counted.is_empty() {
            "0".to_string()
        } else {
            let n: usize = counted.iter().map(|c| c.1).sum();
            let parts: Vec<String> = counted.iter().map(|(r, c)| format!("{c} {r}")).collect();
            format!("{n} ({})", parts.join(", "))
        };
        let fmt = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.1}"));
        let med_max = |f: &dyn Fn(&PlantOutcome) -> f64| {
            let mut per: Vec<f64> = ok.iter().map(|o| f(o) / set.subsystems as f64).collect();
            per.sort_by(f64::total_cmp);
            format!(
                "{} / {}",
                fmt(per.get(per.len() / 2).copied()),
                fmt(per.last().copied())
            )
        };
        let get = |f: &dyn Fn(&Sizes) -> f64| {
            ok.iter()
                .filter_map(|o| o.result.as_ref().ok().map(f))
                .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))))
        };
        let _ = writeln!(
            s,
            "| {nx} | {} | {} | {inf_cell} | {budget} | {} | {} | {} | {} | {} | {} | {} |",
            rows.len(),
            ok.len(),
            med_max(&|o| o.local_seconds),
            med_max(&|o| o.seconds),
            get(&|r| r.qp_rows as f64).map_or("-".into(), |v| format!("{v:.0}")),
            get(&|r| r.tube_rows as f64).map_or("-".into(), |v| format!("{v:.0}")),
            get(&|r| r.template_excess).map_or("-".into(), |v| format!("{:.2}%", 100.0 * v)),
            get(&|r| r.jump_factor).map_or("-".into(), |v| format!("{v:.1}")),
            get(&|r| r.contraction).map_or("-".into(), |v| format!("{v:.4}")),
        );
    }
    s
}
