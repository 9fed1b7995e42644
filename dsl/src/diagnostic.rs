//! The one diagnostic type of mbd, shared by the parser and the compiler.
//!
//! A diagnostic has a severity, a stable [`Code`], a message, labelled spans (the first is the
//! primary one) and an optional hint. Rendering (file:line:col, the source line, the span
//! underlined) lives in the compiler, which owns the terminal-facing side.

use crate::Span;

/// How bad it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    /// The model is still accepted.
    Warning,
    /// The model is rejected.
    Error,
}

/// A stable diagnostic code, such as `E0101 unknown name`. Codes never change meaning; the
/// language reference lists every one of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Code {
    /// `E` + four digits for errors, `W` + four digits for warnings.
    pub id: &'static str,
    /// A few words saying what the code is about.
    pub title: &'static str,
}

/// A text attached to a span.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// Where.
    pub span: Span,
    /// What about it (may be empty).
    pub text: String,
}

/// One finding about a model.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// Its stable code.
    pub code: Code,
    /// One sentence, lower case, no full stop.
    pub message: String,
    /// Labelled spans; the first is the primary one.
    pub labels: Vec<Label>,
    /// How to fix it, when there is something useful to say.
    pub hint: Option<String>,
}

impl Diagnostic {
    /// An error with a primary label.
    pub fn error(
        code: Code,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Diagnostic {
            severity: Severity::Error,
            code,
            message: message.into(),
            labels: vec![Label {
                span,
                text: label.into(),
            }],
            hint: None,
        }
    }

    /// A warning with a primary label.
    pub fn warning(
        code: Code,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message, span, label)
        }
    }

    /// The same with a hint.
    pub fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }

    /// The same with one more label.
    pub fn with_label(mut self, span: Span, text: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            text: text.into(),
        });
        self
    }

    /// The primary span.
    pub fn span(&self) -> Span {
        self.labels.first().map_or_else(Span::default, |l| l.span)
    }

    /// Whether it rejects the model.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// The syntax diagnostic codes (E00xx). The compiler's codes continue from E0100.
pub mod codes {
    use super::Code;

    /// The text does not follow the grammar.
    pub const SYNTAX: Code = Code {
        id: "E0001",
        title: "syntax error",
    };
    /// A number literal that is not a finite `f64`.
    pub const BAD_NUMBER: Code = Code {
        id: "E0002",
        title: "number out of range",
    };
    /// A word at the start of an item that is no item keyword.
    pub const UNKNOWN_ITEM: Code = Code {
        id: "E0003",
        title: "unknown item keyword",
    };

    /// Brackets nested deeper than the parser accepts.
    pub const TOO_DEEP: Code = Code {
        id: "E0004",
        title: "nesting too deep",
    };

    /// Every syntax code.
    pub const ALL: &[Code] = &[SYNTAX, BAD_NUMBER, UNKNOWN_ITEM, TOO_DEEP];
}
