//! Parse and check time of the reference models (the language issue's target: the pump model
//! well under 50 ms).

use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated/models");
    for name in ["sdof_amb", "rotating_cantilever", "maglev_pump"] {
        let text = std::fs::read_to_string(root.join(format!("{name}.mbd"))).unwrap_or_default();
        let source = mbd_compiler::Source::new(name, text);
        assert!(mbd_compiler::check_source(&source).is_ok(), "{name} checks");
        c.bench_function(&format!("parse+check {name}"), |b| {
            b.iter(|| mbd_compiler::check_source(std::hint::black_box(&source)).is_ok())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
