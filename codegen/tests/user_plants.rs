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
            // the stability argument's contraction, which verify checked
            Ok(z) => assert!(
                z.contraction < 1.0 && z.jump_factor.is_finite(),
                "plant {}: {z:?}",
                o.seed
            ),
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

/// A plant with a 5-state neighbour of a 2-state subsystem: W of the
/// 2-state one images the 5-state deviation set into the plane. By the lift
/// and Fourier-Motzkin that ran for more than 10 minutes (past its phase
/// budget, which nothing inside the elimination checks); by the support
/// function (`poly::planar`) the whole plant designs in about 12 s.
#[test]
fn a_planar_disturbance_set_from_a_five_state_neighbour_designs() {
    let shape = dswmpc_codegen::spec::generate::RandomPlant {
        seed: 1,
        subsystems: 4,
        nx: (2, 6),
        nu: (1, 3),
        ..Default::default()
    };
    let text = dswmpc_codegen::spec::generate::random_spec(&shape).replacen(
        "\n[[subsystem]]",
        "\n[design]\ncentralized_max_states = 1\n\n[[subsystem]]",
        1,
    );
    let (result, seconds, _) =
        dswmpc_codegen::campaign::design_one(&text, "5-state neighbour", 180.0);
    let sizes = result.unwrap_or_else(|e| panic!("after {seconds:.1} s: {e}"));
    eprintln!("designed in {seconds:.1} s: {sizes:?}");
    assert!(sizes.contraction < 1.0);
}
