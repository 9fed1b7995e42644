//! Compiles the models that code generation supports into `OUT_DIR` (see `src/lib.rs`).

/// The models compiled here, relative to this crate: the paper's three reference models,
/// three rigid mechanisms and a failing bearing.
pub const MODELS: &[&str] = &[
    "models/sdof_amb.mbd",
    "models/rotating_cantilever.mbd",
    "models/maglev_pump.mbd",
    "models/double_pendulum.mbd",
    "models/chain20.mbd",
    "models/mechanism.mbd",
    "models/amb_faults.mbd",
];

/// A model whose params are named by every Rust keyword of editions 2015 to 2024, each with
/// one and two trailing underscores beside it (`type`, `type_`, `type__`), and the words that
/// cannot be raw identifiers (`self`, `crate`, `_`, ...): this crate compiling its generated
/// code is the test that every name the language accepts becomes a valid identifier, and two
/// names never one.
fn adversarial_names() -> String {
    let keywords = mbd_compiler::emit::names::KEYWORDS;
    let params: String = keywords
        .iter()
        .chain(&["_"])
        .flat_map(|k| ["", "_", "__"].map(|tail| format!("param {k}{tail} = 1.0\n")))
        .collect();
    format!(
        "model adversarial_names\n\n{params}\
         body b {{ mass = type + type_ + self + _ inertia = diag(1, 1, 1) }}\n"
    )
}

fn main() {
    let out = std::path::PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let adversarial = out.join("adversarial_names.mbd");
    if let Err(e) = std::fs::write(&adversarial, adversarial_names()) {
        eprintln!("{}: {e}", adversarial.display());
        std::process::exit(1);
    }
    let builder = MODELS
        .iter()
        .fold(mbd_compiler::Builder::new().contract_only(), |b, m| {
            b.model(m)
        })
        .model(adversarial);
    if let Err(e) = builder.compile() {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
