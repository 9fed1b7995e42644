//! Fuzzes the parser and the pretty printer: no input panics, and whatever parses cleanly
//! prints to text that parses to the same tree.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let parse = mbd_dsl::parse(text);
    if parse.diagnostics.is_empty() {
        let printed = mbd_dsl::print_file(&parse.file);
        let again = mbd_dsl::parse(&printed);
        assert!(again.diagnostics.is_empty());
        assert_eq!(again.file, parse.file);
    }
});
