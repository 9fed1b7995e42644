//! Parses a file and prints the pretty-printed text and diagnostics (a debugging aid).
fn main() {
    let path = std::env::args().nth(1).unwrap_or_default();
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let parse = mbd_dsl::parse(&text);
    print!("{}", mbd_dsl::print_file(&parse.file));
    for d in &parse.diagnostics {
        let (l, c) = mbd_dsl::line_col(&text, d.span().start);
        eprintln!("{l}:{c}: {} {}: {}", d.code.id, d.code.title, d.message);
    }
}
