//! The compiler's diagnostic codes and the rendering of diagnostics with miette.
//!
//! Codes are stable: a code never changes meaning, and every code is listed with an example in
//! the language reference (`docs/language.md`), which a test checks.

use mbd_dsl::{Code, Diagnostic, Severity};

/// The semantic diagnostic codes (the parser's are in [`mbd_dsl::diagnostic::codes`]).
pub mod codes {
    use mbd_dsl::Code;

    macro_rules! codes {
        ($($name:ident = $id:literal, $title:literal;)*) => {
            $(
                #[doc = $title]
                pub const $name: Code = Code { id: $id, title: $title };
            )*
            /// Every semantic code, in order.
            pub const ALL: &[Code] = &[$($name),*];
        };
    }

    codes! {
        MODEL_HEADER = "E0100", "model header missing or misplaced";
        DUPLICATE_NAME = "E0101", "name declared twice";
        RESERVED_NAME = "E0102", "built-in name redeclared";
        UNKNOWN_NAME = "E0103", "unknown name";
        UNKNOWN_FUNCTION = "E0104", "unknown function";
        DUPLICATE_GRAVITY = "E0105", "gravity given twice";
        CYCLE = "E0106", "definition depends on itself";
        TYPE_MISMATCH = "E0201", "type mismatch";
        VARIABILITY = "E0202", "value varies where it may not";
        ARGUMENTS = "E0203", "wrong arguments";
        OPERANDS = "E0204", "operator does not apply to these operands";
        DOMAIN = "E0205", "mathematical domain error";
        COMPONENT = "E0206", "no such component";
        MARKER = "E0207", "invalid marker";
        UNKNOWN_FIELD = "E0301", "unknown field";
        MISSING_FIELD = "E0302", "required field missing";
        DUPLICATE_FIELD = "E0303", "field given twice";
        CONFLICTING_FIELDS = "E0304", "conflicting fields";
        UNKNOWN_KIND = "E0305", "unknown element kind";
        MISPLACED_ENTRY = "E0306", "entry not allowed here";
        NON_POSITIVE_MASS = "E0401", "mass not positive";
        INERTIA_NOT_SPD = "E0402", "inertia not symmetric positive definite";
        INERTIA_TRIANGLE = "E0403", "inertia violates the triangle inequality";
        MATERIAL = "E0404", "impossible material constant";
        ZERO_LENGTH = "E0405", "element of zero length";
        SECTION = "E0406", "impossible cross-section";
        IMPROPER_TRANSFER = "E0407", "improper transfer function";
        AIR_GAP = "E0408", "air gap not positive";
        ZERO_AXIS = "E0409", "zero axis";
        SELF_CONNECTION = "E0410", "element connects a body to itself";
        NO_NODE = "E0411", "no shaft node there";
        ELEMENT_COUNT = "E0412", "element count not a positive integer";
        CLEARANCE = "E0413", "touchdown clearance not inside the air gap";
        ZERO_DENOMINATOR = "E0414", "transfer function with zero denominator";
        NEGATIVE = "E0415", "negative value where none is possible";
        BEARING_GAIN = "E0416", "impossible bearing coefficient";
        REDUNDANT_JOINTS = "E0417", "redundant joints";
        CONTACT = "E0418", "impossible touchdown bearing value";
        SIGNAL = "E0419", "impossible signal value";
        RECORD = "E0420", "unreadable signal record";
        UNUSED_PARAM = "W0001", "param never used";
        UNUSED_ITEM = "W0002", "const or transfer function never used";
    }
}

/// Every diagnostic code of mbd, syntax and semantic.
pub fn all_codes() -> impl Iterator<Item = Code> {
    mbd_dsl::diagnostic::codes::ALL
        .iter()
        .chain(codes::ALL)
        .copied()
}

/// How to render: plain ASCII (logs, snapshots) or Unicode with colour (a terminal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// ASCII art, no colour.
    Plain,
    /// Unicode box drawing and ANSI colour.
    Fancy,
}

/// Renders diagnostics of one file as `file:line:col`, the source lines with the spans
/// underlined, labels and hints, in source order.
pub fn render(name: &str, text: &str, diagnostics: &[Diagnostic], style: Style) -> String {
    use miette::{
        GraphicalReportHandler, GraphicalTheme, LabeledSpan, MietteDiagnostic, NamedSource, Report,
    };

    let theme = match style {
        Style::Plain => GraphicalTheme::none(),
        Style::Fancy => GraphicalTheme::unicode(),
    };
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(100)
        .with_links(false);
    let mut out = String::new();
    for d in diagnostics {
        let labels = d.labels.iter().enumerate().map(|(i, l)| {
            let label = (!l.text.is_empty()).then(|| l.text.clone());
            let start = l.span.start.min(text.len());
            let span = (start, l.span.end.min(text.len()).saturating_sub(start));
            if i == 0 {
                LabeledSpan::new_primary_with_span(label, span)
            } else {
                LabeledSpan::new_with_span(label, span)
            }
        });
        let severity = match d.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        };
        let mut md = MietteDiagnostic::new(d.message.clone())
            .with_code(format!("{} {}", d.code.id, d.code.title))
            .with_severity(severity)
            .with_labels(labels);
        if let Some(hint) = &d.hint {
            md = md.with_help(hint.clone());
        }
        let report = Report::new(md).with_source_code(NamedSource::new(name, text.to_string()));
        if handler.render_report(&mut out, report.as_ref()).is_err() {
            let (line, col) = mbd_dsl::line_col(text, d.span().start);
            out.push_str(&format!(
                "{name}:{line}:{col}: {} {}\n",
                d.code.id, d.message
            ));
        }
    }
    out
}
