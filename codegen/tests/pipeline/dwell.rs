use super::*;

// ---------------------------------------------------------------------------
// The dwell-time certificate (verify::dwell, docs/notes.md Theorem 2)

pub(crate) fn scalar_pair(design: &str) -> Spec {
    let text = include_str!("../../../examples/small/scalar-pair.toml").to_string() + design;
    parse_spec(&text, "scalar-pair.toml").expect("scalar-pair parses")
}

/// On the paper's examples the certificate exists but fails at their dwell
/// time, and the floor shows that no P can make this Lyapunov function
/// certify d = 3 with the design's gains.
#[test]
fn the_dwell_certificate_of_example1_fails_at_its_dwell_time_above_its_floor() {
    let v = example(1);
    let c = v.dwell.as_ref().expect("the certificate is computed");
    println!("{c:?}");
    assert!(c.lyapunov_slack > 0.0 && c.rate > 0.0 && c.growth.is_finite());
    assert!(!c.holds(), "{c:?}");
    assert!(c.margin < 0.0);
    let ds = c.certified_dwell.expect("a finite d*");
    // the condition holds at d* and fails just below it
    assert!(c.margin_at(ds as usize) > 0.0 && c.margin_at(ds as usize - 1) <= 0.0);
    // mu >= its floor for any P (the design's P is one), and the floor
    // alone excludes d = 3
    assert!(c.jump_floor <= c.jump + 1e-9, "{c:?}");
    assert!(c.dwell_floor > 3.0, "{c:?}");
    // the growth bound sits above the unconstrained value's quadratic part
    assert!(c
        .per_subsystem
        .iter()
        .all(|g| g.constant >= g.quadratic && g.radius > 0.0));
}

/// With Lyapunov slack (design.lyapunov_slack) the certificate covers a
/// finite dwell time on a small plant, verify's check passes where the spec
/// asks for a dwell time at or above d*, and fails just below it.
#[test]
fn verify_certifies_a_dwell_time_with_slack_and_refuses_one_below_it() {
    let v = design_ok(&scalar_pair("\n[design]\nlyapunov_slack = 1.0\n"));
    let c = v.dwell.as_ref().expect("the certificate is computed");
    println!("{c:?}");
    let base = design_ok(&scalar_pair(""));
    let c0 = base.dwell.as_ref().unwrap();
    // the slack is the rate's source: 1e5 times more of it, d* 1e3 times shorter
    assert!(c.lyapunov_slack > 1e5 * c0.lyapunov_slack, "{c:?} {c0:?}");
    assert!(c.certified_dwell.unwrap() * 1e3 < c0.certified_dwell.unwrap());
    // ... at the price of a larger P, so a larger jump
    assert!(c.jump > c0.jump);
    let ds = c.certified_dwell.unwrap() as usize;
    assert!(ds < 2_000, "d* = {ds}");
    let at = |d: usize| {
        scalar_pair(&format!(
            "\n[design]\nlyapunov_slack = 1.0\ncertify_dwell = {d}\n"
        ))
    };
    let ok = design_ok(&at(ds));
    let check = ok
        .checks
        .iter()
        .find(|c| c.name.contains("certify_dwell"))
        .expect("the check is run when the spec asks");
    assert!(check.passed() && check.margin > 0.0);
    match design_and_verify(&at(ds - 1), &NoProgress) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("dwell-time stability certificate covers dwell"),
                "{msg}"
            );
        }
        Ok(_) => panic!("dwell {} below d* = {ds} was certified", ds - 1),
    }
}

/// The tables' identity: design.json's `tables_digest` is the SHA-256 of the
/// tables file's body, the file carries it after its magic, and the
/// generated tables.rs and the arena's tables carry its first three bytes.
#[test]
fn the_tables_digest_is_the_same_in_design_json_the_file_and_tables_rs() {
    use dswmpc_codegen::lower::file;
    let v = example(1);
    let json = emit::json::design_json(&v.design, &v.lowered, &v.checks, &v.dwell).expect("json");
    let d = file::digest(&v.lowered.plant);
    assert_eq!(json["tables_digest"], file::hex(&d));
    let bytes = file::to_bytes(&v.lowered.plant);
    assert_eq!(&bytes[16..48], &d[..]);
    let back = file::from_bytes(&bytes).expect("the file reads back");
    assert_eq!(file::digest(&back), d);
    let rs = emit::tables::tables_rs(&v.design, &v.lowered).expect("tables.rs");
    let want = format!(
        "digest: TablesDigest([{:#04x}, {:#04x}, {:#04x}])",
        d[0], d[1], d[2]
    );
    assert!(rs.contains(&want), "tables.rs lacks {want}");
    let arena = bumpalo::Bump::new();
    assert_eq!(
        v.lowered.plant.tables_in::<f64>(&arena).digest.0,
        [d[0], d[1], d[2]]
    );
    // another design, another digest
    let other = example(2);
    assert_ne!(file::digest(&other.lowered.plant), d);
}
