fn main() {
    let path = std::env::args().nth(1).unwrap();
    let spec = dswmpc_codegen::spec::read_spec(std::path::Path::new(&path)).unwrap();
    let t0 = std::time::Instant::now();
    let d = dswmpc_codegen::design::design(&spec, &dswmpc_codegen::design::NoProgress);
    println!("time {:?}", t0.elapsed());
    match d {
        Err(e) => println!("ERR {e}"),
        Ok(d) => {
            println!(
                "lyap margin {} radius {:?}",
                d.lyapunov_margin,
                &d.collective_radius[..d.collective_radius.len().min(5)]
            );
            for (i, s) in d.subsystems.iter().enumerate() {
                println!(
                    "S{} K={} P={} E bbox={:?} Eu={:?} rci_it={}",
                    i + 1,
                    s.k,
                    s.p,
                    s.e.bounding_box(),
                    s.eu.bounding_box(),
                    s.rci_iterations
                );
                for m in &s.modes {
                    println!(
                        "  mode {} tops {} Z facets {} s={} alpha={:.2e} Zbox={:?}",
                        m.name,
                        m.topologies.len(),
                        m.z.len(),
                        m.z_terms,
                        m.z_alpha,
                        m.z.bounding_box()
                    );
                    println!(
                        "     dE {:?} Xhat {:?} Uhat {:?}",
                        m.de.bounding_box(),
                        m.xhat.bounding_box(),
                        m.uhat.bounding_box()
                    );
                    println!(
                        "     Xf {:?} ({} facets)  T {:?} ({} facets)",
                        m.xf.bounding_box(),
                        m.xf.len(),
                        m.t.bounding_box(),
                        m.t.len()
                    );
                }
            }
            let t1 = std::time::Instant::now();
            let checks = dswmpc_codegen::verify::verify(&d);
            println!(
                "verify: {} checks in {:?}, failed {}",
                checks.len(),
                t1.elapsed(),
                checks.iter().filter(|c| !c.passed()).count()
            );
            for c in checks.iter().filter(|c| !c.passed()) {
                println!(
                    "  FAIL {:?} {:?} {} margin {:.3e}",
                    c.subsystem, c.mode, c.name, c.margin
                );
            }
            if let Some(m) = d
                .subsystems
                .get(2)
                .and_then(|s| s.modes.iter().find(|m| m.name == "{2,4}"))
            {
                println!("S3 {{2,4}} W = {:?} bbox {:?}", m.w, m.w.bounding_box());
                println!(
                    "E2 {:?}  E4 {:?}",
                    d.subsystems[1].e.bounding_box(),
                    d.subsystems[3].e.bounding_box()
                );
            }
            let minm = checks
                .iter()
                .map(|c| c.margin)
                .fold(f64::INFINITY, f64::min);
            println!("min margin {minm:.3e}");
            match &d.centralized {
                Ok(c) => println!(
                    "central: terminal {} rows, it {}",
                    c.terminal.len(),
                    c.iterations
                ),
                Err(e) => println!("central: {e}"),
            }
            match &d.decentralized {
                Ok(c) => println!(
                    "decentral ok: {:?}",
                    c.modes
                        .iter()
                        .map(|m| m.iter().map(|x| x.t.len()).collect::<Vec<_>>())
                        .collect::<Vec<_>>()
                ),
                Err(e) => println!("decentral: {e}"),
            }
        }
    }
}
#[allow(dead_code)]
fn unused() {}
