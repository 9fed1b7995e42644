//! Prints the size of every kernel of a model: inputs, outputs and tape instructions of its
//! residual, Jacobian and acceleration-level code (what `ARCHITECTURE.md` quotes).
fn main() {
    let path = std::env::args().nth(1).unwrap_or_default();
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let model = match mbd_compiler::check_source(&mbd_compiler::Source::new(path.clone(), text)) {
        Ok(m) => m,
        Err(f) => {
            eprint!("{}", f.render(mbd_compiler::Style::Plain));
            std::process::exit(1);
        }
    };
    let dae = match mbd_compiler::lower::lower(&model) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    println!(
        "{:<24} {:>6} {:>6} {:>8} {:>8} {:>8} {:>8}",
        "kernel", "inputs", "rows", "res ops", "jac nnz", "jac ops", "acc ops"
    );
    for k in &dae.kernels {
        let tape =
            |e: Vec<mbd_compiler::dag::ExprId>| mbd_compiler::dag::Tape::new(&k.dag, &e).ops.len();
        let res = tape(k.residual.iter().map(|r| r.1).collect());
        let jac = tape(k.jacobian.iter().map(|j| j.2).collect());
        let acc = tape(k.accel.iter().map(|a| a.1).collect());
        println!(
            "{:<24} {:>6} {:>6} {:>8} {:>8} {:>8} {:>8}",
            k.name,
            k.inputs.len(),
            k.residual.len(),
            res,
            k.jacobian.len(),
            jac,
            acc
        );
    }
}
