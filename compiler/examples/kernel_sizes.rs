//! Prints the size of every kernel of a model: inputs, outputs and tape instructions of its
//! residual, Jacobian and acceleration-level code (`mbd_compiler::emit::kernel_sizes`, what the
//! emitter's snapshot in `generated/snapshots/` pins).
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
    let dae = match mbd_compiler::symbolic(&model) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let schedule = mbd_compiler::cse::cse(&dae);
    println!("{}", mbd_compiler::emit::KernelSize::HEADER);
    for size in mbd_compiler::emit::kernel_sizes(&dae, &schedule) {
        println!("{size}");
    }
}
