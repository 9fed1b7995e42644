//! The `.mbd` model language: its pest grammar (`mbd.pest`), a span-carrying syntax tree
//! ([`ast`]), the parser with error recovery ([`parse()`]), syntax [`Diagnostic`]s and a pretty
//! printer ([`print_file`]) whose output parses back to an equal tree.
//!
//! This crate is syntax only: it never resolves a name or knows what a bearing does. The
//! compiler's `resolve` and `check` stages give the tree its meaning.
//!
//! ```
//! let parse = mbd_dsl::parse("model m\nparam k = 2 * pi\n");
//! assert!(parse.diagnostics.is_empty());
//! assert_eq!(mbd_dsl::print_file(&parse.file), "model m\n\nparam k = 2 * pi\n");
//! ```

pub mod ast;
pub mod diagnostic;
mod parse;
mod print;
mod span;

pub use diagnostic::{Code, Diagnostic, Label, Severity};
pub use parse::{MAX_NESTING, Parse, nearest, parse};
pub use print::{print_expr, print_file, print_number};
pub use span::{Span, line_col};
