//! The checks of `signal NAME = KIND { .. }`: its kind, the fields that kind takes, their
//! rules, and for a `record` its CSV file, read here so that a bad file is a located
//! diagnostic of the model, not a failed run.

use mbd_dsl::ast::{ExprKind, Field, Item};
use mbd_dsl::{Diagnostic, Span};

use super::Checker;
use super::fields::{SIGNAL, SIGNAL_KINDS};
use super::items::field_span;
use super::rules::{self, RuledBlock};
use crate::diagnostics::codes;
use crate::model::{Signal, SignalKind};

/// The largest record file read, bytes (as large as a model file may be).
const RECORD_LIMIT: u64 = crate::read::MODEL_LIMIT;

impl Checker<'_> {
    pub(super) fn signal(&mut self, item: &Item, name: String, at: Span) -> Option<Signal> {
        let fields = self.fields("signal", SIGNAL, item.block.as_ref(), false);
        let block = RuledBlock {
            what: "signal",
            specs: SIGNAL,
            fields: &fields,
            at,
            item: format!("signal `{name}`"),
        };
        self.apply_rules(&block, rules::SIGNAL);
        let kind = self.signal_kind(item, at)?;
        let (_, takes, requires) = SIGNAL_KINDS.iter().find(|(k, ..)| *k == kind)?;
        for f in &fields {
            if !takes.contains(&f.name.text.as_str()) {
                let owner = SIGNAL_KINDS
                    .iter()
                    .find(|(_, t, _)| t.contains(&f.name.text.as_str()))
                    .map_or("", |(k, ..)| k);
                self.diagnostics.push(
                    Diagnostic::error(
                        codes::CONFLICTING_FIELDS,
                        format!("a `{kind}` signal takes no `{}`", f.name.text),
                        f.name.span,
                        format!("a field of `{owner}`"),
                    )
                    .with_hint(format!("a `{kind}` signal takes: {}", takes.join(", "))),
                );
            }
        }
        for &required in *requires {
            if field_span(&fields, required).is_none() {
                let spec = SIGNAL.iter().find(|s| s.name == required)?;
                self.diagnostics.push(
                    Diagnostic::error(
                        codes::MISSING_FIELD,
                        format!("a `{kind}` signal needs `{required}`"),
                        at,
                        format!("`{required}` missing"),
                    )
                    .with_hint(format!("add `{required} = ...` ({})", spec.doc)),
                );
            }
        }
        for name in ["file", "column"] {
            self.field("signal", SIGNAL, &fields, name, at);
        }
        let kind = match kind {
            "harmonic" => SignalKind::Harmonic,
            "jonswap" => SignalKind::Jonswap,
            _ => {
                let (path, times, values) = self.record(&fields)?;
                SignalKind::Record {
                    path,
                    times,
                    values,
                }
            }
        };
        Some(Signal { name, kind })
    }

    /// The kind after `signal NAME =`: a bare name of [`SIGNAL_KINDS`].
    fn signal_kind(&mut self, item: &Item, at: Span) -> Option<&'static str> {
        let kinds: Vec<&str> = SIGNAL_KINDS.iter().map(|(k, ..)| *k).collect();
        let (found, span) = match item.value.as_ref().map(|v| (&v.kind, v.span)) {
            Some((ExprKind::Name(id), _)) => (Some(id.text.as_str()), id.span),
            Some((_, span)) => (None, span),
            None => (None, at),
        };
        if let Some(kind) = kinds.iter().find(|k| Some(**k) == found) {
            return Some(kind);
        }
        let msg = match found {
            Some(f) => format!("`{f}` is no kind of signal"),
            None => format!("a signal is one of: {}", kinds.join(", ")),
        };
        let mut d = Diagnostic::error(codes::UNKNOWN_KIND, msg, span, "unknown kind");
        d = match found.and_then(|f| mbd_dsl::nearest(f, kinds.iter().copied())) {
            Some(n) => d.with_hint(format!("did you mean `{n}`?")),
            None => d.with_hint("write `signal NAME = jonswap { .. }` (or harmonic, record)"),
        };
        self.fail(d)
    }

    /// A record's file, times and the samples of its column, from its CSV file.
    fn record(&mut self, fields: &[&Field]) -> Option<(std::path::PathBuf, Vec<f64>, Vec<f64>)> {
        let text_of = |name: &str| {
            let f = fields.iter().find(|f| f.name.text == name)?;
            match &f.value.kind {
                ExprKind::Text(t) => Some((t.clone(), f.value.span)),
                _ => None,
            }
        };
        let (file, file_span) = text_of("file")?;
        let (column, column_span) = text_of("column")?;
        let path = self.dir.join(&file);
        let fail = |message: String, span: Span, label: &str| {
            Diagnostic::error(codes::RECORD, message, span, label.to_string())
        };
        let text = match crate::read::read_text(&path, RECORD_LIMIT) {
            Ok(text) => text,
            Err(e) => {
                return self.fail(
                    fail(
                        format!("cannot read the record `{file}`: {e}"),
                        file_span,
                        "here",
                    )
                    .with_hint(format!(
                        "the path is relative to the model file's directory: {}",
                        path.display()
                    )),
                );
            }
        };
        match parse_record(&text, &column) {
            Ok((times, values)) => Some((path, times, values)),
            Err(RecordError::NoColumn(columns)) => self.fail(
                fail(
                    format!("the record `{file}` has no column `{column}`"),
                    column_span,
                    "no such column",
                )
                .with_hint(format!("its columns are: {}", columns.join(", "))),
            ),
            Err(RecordError::At(line, why)) => self.fail(
                fail(format!("the record `{file}`, line {line}: {why}"), file_span, "this file")
                    .with_hint("a record is a CSV file: a header `t,<columns>`, then one row of numbers per sample, times increasing"),
            ),
        }
    }
}

/// Why a record's text is refused.
#[derive(Debug, PartialEq)]
enum RecordError {
    /// The column is not in the header (which has these).
    NoColumn(Vec<String>),
    /// What is wrong at a line (from 1).
    At(usize, String),
}

/// The times (column `t`, first) and the samples of `column` of a CSV text: a header, then
/// rows of numbers; blank lines and lines starting with `#` are skipped. The times must be
/// finite and increasing, the samples finite, and there must be at least four rows (a cubic).
fn parse_record(text: &str, column: &str) -> Result<(Vec<f64>, Vec<f64>), RecordError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(RecordError::At(1, "the file is empty".into()));
    };
    let names: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    if names.first().map(String::as_str) != Some("t") {
        return Err(RecordError::At(
            header_line,
            format!("the first column must be the time `t`, not `{}`", names[0]),
        ));
    }
    let Some(k) = names.iter().position(|n| n == column) else {
        return Err(RecordError::NoColumn(names));
    };
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (line, row) in lines {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(RecordError::At(
                line,
                format!("{} values for {} columns", cells.len(), names.len()),
            ));
        }
        let number = |cell: &str| match cell.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(RecordError::At(
                line,
                format!("`{cell}` is not a finite number"),
            )),
        };
        let (t, v) = (number(cells[0])?, number(cells[k])?);
        if let Some(&last) = times.last()
            && t <= last
        {
            return Err(RecordError::At(
                line,
                format!("the time {t} does not increase (the row before is at {last})"),
            ));
        }
        times.push(t);
        values.push(v);
    }
    if times.len() < 4 {
        return Err(RecordError::At(
            header_line,
            format!("{} rows: a record needs at least four", times.len()),
        ));
    }
    Ok((times, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_gives_its_column_or_says_what_is_wrong() {
        let text = "# a voyage\nt, heave, roll\n0, 1, 2\n0.5, 3, 4\n\n1, 5, 6\n1.5, 7, 8\n";
        assert_eq!(
            parse_record(text, "roll"),
            Ok((vec![0.0, 0.5, 1.0, 1.5], vec![2.0, 4.0, 6.0, 8.0]))
        );
        assert_eq!(
            parse_record(text, "pitch"),
            Err(RecordError::NoColumn(vec![
                "t".into(),
                "heave".into(),
                "roll".into()
            ]))
        );
        let bad = "t,x\n0,1\n1,nan\n";
        assert_eq!(
            parse_record(bad, "x"),
            Err(RecordError::At(3, "`nan` is not a finite number".into()))
        );
        let back = "t,x\n0,1\n1,2\n1,3\n2,4\n";
        assert!(matches!(
            parse_record(back, "x"),
            Err(RecordError::At(4, _))
        ));
        let short = "t,x\n0,1\n1,2\n2,3\n";
        assert!(matches!(
            parse_record(short, "x"),
            Err(RecordError::At(1, _))
        ));
        assert!(matches!(
            parse_record("x,t\n", "x"),
            Err(RecordError::At(1, _))
        ));
        assert!(matches!(
            parse_record("t,x\n0,1,2\n", "x"),
            Err(RecordError::At(2, _))
        ));
    }
}
