use super::*;

// ---------------------------------------------------------------------------
// 4. Determinism
// ---------------------------------------------------------------------------

#[test]
fn example1_outputs_are_deterministic() {
    let v1 = example(1);
    let v2 = design_ok(&example_spec(1));
    let t1 = emit::tables::tables_rs(&v1.design, &v1.lowered).expect("tables");
    let t2 = emit::tables::tables_rs(&v2.design, &v2.lowered).expect("tables");
    assert!(
        t1.len() > 1000 && t1.contains("f32") && t1.contains("f64"),
        "tables.rs too short"
    );
    assert!(
        t1 == t2,
        "tables.rs differs between two designs of Example 1"
    );
    let j1 = serde_json::to_string(
        &emit::json::design_json(&v1.design, &v1.lowered, &v1.checks, &v1.dwell).expect("json"),
    )
    .unwrap();
    let j2 = serde_json::to_string(
        &emit::json::design_json(&v2.design, &v2.lowered, &v2.checks, &v2.dwell).expect("json"),
    )
    .unwrap();
    assert!(j1.contains("\"subsystems\""));
    assert!(
        j1 == j2,
        "design.json differs between two designs of Example 1"
    );
}
