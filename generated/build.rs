//! Compiles the models that code generation supports into `OUT_DIR` (see `src/lib.rs`).

/// The models compiled here, relative to this crate. The reference models of the paper
/// (`sdof_amb`, `rotating_cantilever`, `maglev_pump`) join when their elements lower.
pub const MODELS: &[&str] = &[
    "models/double_pendulum.mbd",
    "models/chain20.mbd",
    "models/mechanism.mbd",
];

fn main() {
    let builder = MODELS
        .iter()
        .fold(mbd_compiler::Builder::new(), |b, m| b.model(m));
    if let Err(e) = builder.compile() {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
