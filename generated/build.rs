//! Compiles the models that code generation supports into `OUT_DIR` (see `src/lib.rs`).

/// The models compiled here, relative to this crate: the paper's three reference models and
/// three rigid mechanisms.
pub const MODELS: &[&str] = &[
    "models/sdof_amb.mbd",
    "models/rotating_cantilever.mbd",
    "models/maglev_pump.mbd",
    "models/double_pendulum.mbd",
    "models/chain20.mbd",
    "models/mechanism.mbd",
];

fn main() {
    let builder = MODELS
        .iter()
        .fold(mbd_compiler::Builder::new().contract_only(), |b, m| {
            b.model(m)
        });
    if let Err(e) = builder.compile() {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
