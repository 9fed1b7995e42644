//! Compiles `models/spindle.mbd` into `OUT_DIR/spindle.rs` (included by `src/lib.rs`). A
//! mistake in the model fails the build with the rendered diagnostics.

fn main() {
    if let Err(e) = mbd_compiler::Builder::new()
        .model("models/spindle.mbd")
        .compile()
    {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
