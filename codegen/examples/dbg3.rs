use dswmpc_codegen::design::*;
struct P(std::cell::RefCell<Option<(String, std::time::Instant)>>);
impl Progress for P {
    fn step(&self, n: &str, _: u64) {
        *self.0.borrow_mut() = Some((n.to_string(), std::time::Instant::now()));
    }
    fn tick(&self) {}
    fn done(&self) {
        if let Some((n, t)) = self.0.borrow_mut().take() {
            eprintln!("{n}: {:?}", t.elapsed());
        }
    }
}
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let spec = dswmpc_codegen::spec::read_spec(std::path::Path::new(&path)).unwrap();
    let t = std::time::Instant::now();
    let r = dswmpc_codegen::design_and_verify(&spec, &P(Default::default()));
    eprintln!("total {:?} ok={}", t.elapsed(), r.is_ok());
    if let Err(e) = r {
        eprintln!("{e}");
    }
}
