//! The plants users bring, drawn from a seed (`campaign::user_plant`: 3-5
//! subsystems, 2-4 states and 1-2 inputs each, state and input couplings,
//! next topology known or unknown): each is designed and verified, or
//! refused with a message naming its set; none runs over its budget (3
//! minutes here, three times the minute, so that a loaded CI machine
//! does not fail it on time) and none fails otherwise. The time per plant is
//! a benchmark, not a test: `dswmpc-codegen campaign --users --seeds 50
//! --max-seconds 60` runs the family's first 50 (docs/benchmarks.md).

use dswmpc_codegen::campaign::{run_users, users_table};
use dswmpc_codegen::DesignError;

#[test]
fn every_users_plant_is_designed_or_refused_within_its_budget() {
    let outcomes = run_users(1..=6, 180.0, &mut |l| eprintln!("{l}"));
    eprintln!("{}", users_table(&outcomes));
    for o in &outcomes {
        match &o.result {
            Ok(_) => {}
            Err(DesignError::Infeasible { set, message, .. }) => {
                assert!(
                    !set.is_empty() && !message.is_empty(),
                    "plant {}: a refusal without a reason",
                    o.seed
                );
            }
            Err(e) => panic!("plant {} ({} subsystems): {e}", o.seed, o.subsystems),
        }
    }
    // not vacuous: most of the family designs
    let designed = outcomes.iter().filter(|o| o.result.is_ok()).count();
    assert!(
        designed * 2 >= outcomes.len(),
        "{designed} of {} designed",
        outcomes.len()
    );
    // both kinds of topology knowledge are in the draw
    assert!(outcomes.iter().any(|o| o.next_known) && outcomes.iter().any(|o| !o.next_known));
}
