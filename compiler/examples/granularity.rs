//! Writes a model's generated code at both granularities (per kind, the default; and fully
//! flattened per instance with data folded) into a directory, for the size and rustc-time
//! comparison recorded in ARCHITECTURE.md: `cargo run --release -p mbd-compiler --example
//! granularity -- generated/models/chain20.mbd OUT_DIR`.
use mbd_compiler::emit::{Granularity, Origin, emit_with};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(path), Some(out)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: granularity MODEL.mbd OUT_DIR");
        std::process::exit(2);
    };
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let model =
        match mbd_compiler::check_source(&mbd_compiler::Source::new(path.clone(), text.clone())) {
            Ok(m) => m,
            Err(f) => {
                eprint!("{}", f.render(mbd_compiler::Style::Plain));
                std::process::exit(1);
            }
        };
    let result = mbd_compiler::lower::lower(&model).and_then(|dae| {
        let origin = Origin { path, text: &text };
        for (g, name) in [
            (Granularity::PerKind, "per_kind"),
            (Granularity::PerInstance, "per_instance"),
        ] {
            let code = emit_with(&dae, &origin, g)?;
            let file = std::path::Path::new(out).join(format!("{name}.rs"));
            if let Err(e) = std::fs::write(&file, &code) {
                eprintln!("{}: {e}", file.display());
                std::process::exit(1);
            }
            println!(
                "{name}: {} bytes, {} lines",
                code.len(),
                code.lines().count()
            );
        }
        Ok(())
    });
    if let Err(e) = result {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
