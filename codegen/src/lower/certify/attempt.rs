//! The certificate attempted on a subsystem: the exact partition of
//! [`super::tree`] for every local mode and remaining dwell time, within a
//! budget of regions, after a screen that skips partitions plainly out of
//! reach. Where every (mode, delta) is partitioned, the subsystem's worst case
//! over Theta is proved (in exact arithmetic; see [`super::tree`] on
//! rounding) and [`crate::lower::bound`] makes it the tables' cap.

use super::tree::{certify, Certificate, CertifyError, CertifySettings};
use super::{mpqp_of, KernelAt};
use crate::design::Progress;
use crate::error::DesignError;
use dswmpc_kernel::tables::PlantTable;

/// How a subsystem's QP stands against the exact certificate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every (mode, delta) partitioned: `worst` is the largest number of
    /// active-set changes of the kernel's method anywhere in Theta.
    Certified {
        worst: u16,
        /// Regions visited, leaves (sequences) and LPs, over every (mode, delta).
        regions: usize,
        leaves: usize,
        lps: usize,
        /// The controller's own f64 solve at the worst region's witness (its
        /// Chebyshev center) takes exactly `worst` changes: the bound is
        /// attained, not only an upper bound. False where the worst region is
        /// a sliver (radius 0), which the kernel's tolerance may step around.
        attained: bool,
    },
    /// Not attempted: more than a tenth of the draws of Theta follow an
    /// active-set sequence that no other draw follows, so the partition (at
    /// least one leaf per sequence) is far larger than the budget.
    /// `examples/small/scalar-pair.toml`, whose partitions take 1,700-5,500
    /// regions, passes; the paper's subsystems have 82-261 of 300 on their
    /// first (mode, delta) (`scripts/bench-certify.sh` counts them on 20,000
    /// draws).
    OutOfReach {
        mode: usize,
        delta: usize,
        unique: usize,
        draws: usize,
    },
    /// Attempted; the partition of (mode, delta) needed more regions than
    /// `design.certify_max_regions` (or a factorization of it failed:
    /// `lp_failed`).
    Budget {
        mode: usize,
        delta: usize,
        regions: usize,
        lp_failed: bool,
    },
    /// Not attempted: `design.certify_max_regions = 0`, or the tables of a
    /// baseline (their caps stay sampled).
    NotAttempted { why: &'static str },
}

impl Outcome {
    /// The certified worst case, if there is one.
    pub fn certified(&self) -> Option<u16> {
        match self {
            Outcome::Certified { worst, .. } => Some(*worst),
            _ => None,
        }
    }

    /// One line for reports.
    pub fn describe(&self) -> String {
        match self {
            Outcome::Certified {
                worst,
                regions,
                leaves,
                lps,
                attained,
            } => format!(
                "certified: at most {worst} active-set changes over Theta ({regions} regions, {leaves} sequences, {lps} LPs; {})",
                if *attained {
                    "attained by the controller at the worst region's center"
                } else {
                    "the worst region is a sliver: an upper bound"
                }
            ),
            Outcome::OutOfReach {
                mode,
                delta,
                unique,
                draws,
            } => format!(
                "not certified: out of reach (mode {mode}, remaining dwell {delta}: {unique} of {draws} draws of Theta follow a sequence no other draw follows)"
            ),
            Outcome::Budget {
                mode,
                delta,
                regions,
                lp_failed,
            } => {
                if *lp_failed {
                    format!("not certified: a factorization of the partition failed (mode {mode}, remaining dwell {delta}, after {regions} regions)")
                } else {
                    format!("not certified: the partition of mode {mode}, remaining dwell {delta} exceeded {regions} regions (design.certify_max_regions)")
                }
            }
            Outcome::NotAttempted { why } => format!("not certified: not attempted ({why})"),
        }
    }
}

/// One (mode, delta)'s partition, the controller's count at its worst
/// region's center and the time it took.
struct Partitioned {
    result: Result<Certificate, CertifyError>,
    witness_count: u16,
    seconds: f64,
}

/// The screen: true if more than a tenth of `draws` draws of Theta follow
/// an active-set sequence that no other draw follows (`unique` of them). The
/// draws are the bound's own ([`crate::lower::bound`], `THETA_SAMPLES` per
/// (mode, delta), solved by the controller in f64, traced).
pub fn crowded(unique: usize, draws: usize) -> bool {
    10 * unique > draws
}

/// A (mode, delta) the screen found [`crowded`]: `unique` of its draws
/// followed a sequence of their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crowded {
    pub mode: usize,
    pub delta: usize,
    pub unique: usize,
}

/// The certificate of subsystem `i` (module doc), within `max_regions`
/// regions per (mode, delta); `screen` is the first (mode, delta) that the
/// bound's draws of Theta found [`crowded`], with its count of draws on
/// sequences of their own.
pub fn certify_subsystem(
    p64: &PlantTable<'_, f64>,
    i: usize,
    max_regions: usize,
    screen: Option<Crowded>,
    label: Option<&'static str>,
    progress: &dyn Progress,
) -> Result<Outcome, DesignError> {
    if max_regions == 0 {
        return Ok(Outcome::NotAttempted {
            why: "design.certify_max_regions = 0",
        });
    }
    if label.is_some() {
        return Ok(Outcome::NotAttempted {
            why: "the tables of a baseline",
        });
    }
    if let Some(Crowded {
        mode,
        delta,
        unique,
    }) = screen
    {
        return Ok(Outcome::OutOfReach {
            mode,
            delta,
            unique,
            draws: crate::lower::bound::THETA_SAMPLES,
        });
    }
    let settings = CertifySettings {
        max_nodes: max_regions,
        ..CertifySettings::default()
    };
    progress.budget()?;
    let partitions = partition_modes(p64, i, settings);
    let err = |e: String| DesignError::at(Some(i), label, "QP certificate", e);
    let mut total = Total::default();
    for ((mode, delta), r) in partitions {
        let Some(r) = r else {
            continue;
        };
        let p = r.map_err(err)?;
        let c = match p.result {
            Ok(c) => c,
            Err(CertifyError::Budget { nodes }) => {
                return Ok(Outcome::Budget {
                    mode,
                    delta,
                    regions: nodes,
                    lp_failed: false,
                })
            }
            Err(e) => {
                progress.note(&format!(
                    "subsystem {}: certificate of mode {mode}, remaining dwell {delta}: {e}",
                    i + 1
                ));
                return Ok(Outcome::Budget {
                    mode,
                    delta,
                    regions: max_regions,
                    lp_failed: true,
                });
            }
        };
        total.add(&c, p.witness_count);
        progress.note(&format!(
            "subsystem {}: certificate of mode {mode}, remaining dwell {delta}: worst {} ({} at the witness), {} regions, {:.2} s",
            i + 1,
            c.worst,
            p.witness_count,
            c.nodes,
            p.seconds
        ));
    }
    Ok(Outcome::Certified {
        worst: total.worst,
        regions: total.regions,
        leaves: total.leaves,
        lps: total.lps,
        attained: total.attained,
    })
}

/// One (mode, delta)'s partition, or why its multiparametric QP could not
/// be set up.
type Attempt = Result<Partitioned, String>;

/// The partition of every (mode, delta) of subsystem `i`, in order, on the
/// cores (`parallel::map_ordered`); an item after one that failed is
/// skipped (None). Every item before the first that fails is then computed,
/// and that one is, on any timing: the outcome is the same on every run.
fn partition_modes(
    p64: &PlantTable<'_, f64>,
    i: usize,
    settings: CertifySettings,
) -> Vec<((usize, usize), Option<Attempt>)> {
    let modes = p64.subsystems.get(i).map_or(0, |s| s.modes.len());
    let items: Vec<(usize, usize)> = (0..modes)
        .flat_map(|mode| (0..=p64.dwell_time).map(move |delta| (mode, delta)))
        .collect();
    let first_failed = std::sync::atomic::AtomicUsize::new(usize::MAX);
    let indexed: Vec<(usize, (usize, usize))> = items.iter().copied().enumerate().collect();
    let one =
        |&(k, (mode, delta)): &(usize, (usize, usize))| -> Option<Result<Partitioned, String>> {
            if first_failed.load(std::sync::atomic::Ordering::Relaxed) < k {
                return None;
            }
            let t0 = std::time::Instant::now();
            let r = (|| {
                let (qp, layout) = mpqp_of(p64, i, mode, delta)?;
                let c = certify(&qp, settings);
                let witness_count = match &c {
                    // the controller's own rows and scan at the worst region's center
                    Ok(c) => {
                        KernelAt::new(p64, i, mode, delta, layout)
                            .and_then(|mut k| k.solve(&c.witness, 1000))?
                            .1
                    }
                    Err(_) => 0,
                };
                Ok(Partitioned {
                    result: c,
                    witness_count,
                    seconds: t0.elapsed().as_secs_f64(),
                })
            })();
            if !matches!(r, Ok(Partitioned { result: Ok(_), .. })) {
                first_failed.fetch_min(k, std::sync::atomic::Ordering::Relaxed);
            }
            Some(r)
        };
    let results = crate::parallel::map_ordered(&indexed, &one);
    items.into_iter().zip(results).collect()
}

/// The certified (mode, delta) of a subsystem, summed: the worst count,
/// whether a witness attained it, and the regions, leaves and LPs.
#[derive(Default)]
struct Total {
    worst: u16,
    attained: bool,
    regions: usize,
    leaves: usize,
    lps: usize,
}

impl Total {
    fn add(&mut self, c: &Certificate, witness_count: u16) {
        if c.worst > self.worst {
            self.worst = c.worst;
            self.attained = false;
        }
        if c.worst == self.worst && witness_count == c.worst {
            self.attained = true;
        }
        self.regions += c.nodes;
        self.leaves += c.leaves;
        self.lps += c.lps;
    }
}
