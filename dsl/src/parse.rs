//! From text to [`File`]: the pest parser, the Pratt parser for expressions, and item-level
//! error recovery so that one run reports every syntax error of a file.

use std::cell::RefCell;
use std::sync::LazyLock;

use pest::Parser as _;
use pest::iterators::Pair;
use pest::pratt_parser::{Assoc, Op, PrattParser};

use crate::Span;
use crate::ast::{Arg, BinOp, Block, Entry, Expr, ExprKind, Field, File, Ident, Item, ItemKind};
use crate::diagnostic::{Diagnostic, codes};

#[derive(pest_derive::Parser)]
#[grammar = "mbd.pest"]
struct Grammar;

/// What the parser made of a file: every item it could read, and a diagnostic for each stretch
/// it could not. The file is usable only when `diagnostics` holds no error.
#[derive(Clone, Debug)]
pub struct Parse {
    /// The items that parsed, in source order.
    pub file: File,
    /// Syntax errors, in source order.
    pub diagnostics: Vec<Diagnostic>,
}

/// Parses a whole `.mbd` file. Never panics, whatever the text.
///
/// After a syntax error the parser skips to the next line that starts an item (a line whose
/// first word is an item keyword) and goes on, so every broken item is reported once.
pub fn parse(source: &str) -> Parse {
    if let Some(diagnostic) = too_deep(source) {
        return Parse {
            file: File::default(),
            diagnostics: vec![diagnostic],
        };
    }
    pest::set_error_detail(true);
    let starts = item_starts(source);
    let mut file = File::default();
    let mut diagnostics = Vec::new();
    let mut offset = 0;
    while offset <= source.len() {
        let error = match parse_items(source, offset, source.len()) {
            Ok(items) => {
                file.items.extend(items.0);
                diagnostics.extend(items.1);
                break;
            }
            Err(error) => error,
        };
        let at = offset + error_offset(&error);
        diagnostics.push(syntax_diagnostic(source, at, &error));
        // Keep the items before the broken one: the longest prefix ending at an item start
        // (or at the start of the broken line) that parses.
        let line_start = source[..at].rfind('\n').map_or(0, |i| i + 1).max(offset);
        let mut cuts: Vec<usize> = starts
            .iter()
            .copied()
            .filter(|&s| s > offset && s <= at)
            .collect();
        cuts.push(line_start);
        cuts.sort_unstable();
        cuts.dedup();
        for &cut in cuts.iter().rev().take(4) {
            if let Ok((items, diags)) = parse_items(source, offset, cut) {
                file.items.extend(items);
                diagnostics.extend(diags);
                break;
            }
        }
        match starts.iter().find(|&&s| s > at) {
            Some(&next) => offset = next,
            None => break,
        }
    }
    diagnostics.sort_by_key(|d| d.span().start);
    Parse { file, diagnostics }
}

/// The deepest nesting of brackets the parser accepts. Models nest a few levels; the bound keeps
/// the recursive descent (and every later recursive pass) far from the end of the stack.
pub const MAX_NESTING: usize = 64;

/// A diagnostic at the first bracket nested deeper than [`MAX_NESTING`], if there is one.
fn too_deep(source: &str) -> Option<Diagnostic> {
    let mut depth = 0usize;
    for (i, c) in source.char_indices() {
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if depth > MAX_NESTING {
            let message = format!("brackets nested more than {MAX_NESTING} deep");
            return Some(Diagnostic::error(
                codes::TOO_DEEP,
                message,
                Span::new(i, i + 1),
                "too deep",
            ));
        }
    }
    None
}

type Items = (Vec<Item>, Vec<Diagnostic>);

/// Parses `source[from..to]` as a run of whole items, with spans relative to the whole file.
fn parse_items(
    source: &str,
    from: usize,
    to: usize,
) -> Result<Items, Box<pest::error::Error<Rule>>> {
    let text = &source[from..to];
    let mut pairs = Grammar::parse(Rule::items, text).map_err(Box::new)?;
    let builder = Builder {
        source,
        offset: from,
        diagnostics: RefCell::new(Vec::new()),
    };
    let items = pairs
        .next()
        .into_iter()
        .flat_map(|p| p.into_inner())
        .filter(|p| p.as_rule() != Rule::EOI)
        .map(|p| builder.item(p))
        .collect();
    Ok((items, builder.diagnostics.into_inner()))
}

/// The doc comment of the item that starts at byte `start`: the lines right above its line
/// that start with `///` but not `////` (after indentation), top to bottom, each without the
/// `///` and one space after it. A line of anything else, blank lines too, ends the comment.
fn doc_above(source: &str, start: usize) -> String {
    let line_start = source[..start].rfind('\n').map_or(0, |i| i + 1);
    let mut lines: Vec<&str> = source[..line_start]
        .lines()
        .rev()
        .map_while(|line| {
            let text = line.trim_start().strip_prefix("///")?;
            // `////` is a plain comment, as in Rust.
            (!text.starts_with('/')).then_some(text)
        })
        .map(|text| text.strip_prefix(' ').unwrap_or(text).trim_end())
        .collect();
    lines.reverse();
    lines.join("\n")
}

/// Byte offsets of the lines whose first word is an item keyword followed by a name or value
/// (not by `=`, which would make it a field of that name).
fn item_starts(source: &str) -> Vec<usize> {
    let mut starts = Vec::new();
    let mut line_start = 0;
    for line in source.split_inclusive('\n') {
        let indent = line.len() - line.trim_start().len();
        let rest = &line[indent..];
        let word_len = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let after = rest[word_len..].trim_start();
        if ItemKind::from_keyword(&rest[..word_len]).is_some()
            && !after.starts_with('=')
            && word_len < rest.len()
        {
            starts.push(line_start + indent);
        }
        line_start += line.len();
    }
    starts
}

fn error_offset(error: &pest::error::Error<Rule>) -> usize {
    match error.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    }
}

/// Turns a pest error into a diagnostic that says what was expected and what was found.
fn syntax_diagnostic(source: &str, at: usize, error: &pest::error::Error<Rule>) -> Diagnostic {
    let found = token_at(source, at);
    let span = Span::new(at, at + found.len());
    let found_text = if found.is_empty() {
        "the end of the file".to_string()
    } else {
        format!("`{found}`")
    };

    if let Some(diagnostic) = unknown_item(source, at) {
        return diagnostic;
    }
    let mut expected = expected_list(error);
    if expected.is_empty() {
        expected.push("something else".to_string());
    }
    let list = join_or(&expected);
    Diagnostic::error(
        codes::SYNTAX,
        format!("expected {list}, found {found_text}"),
        span,
        format!("expected {list}"),
    )
}

/// A line that reads `WORD NAME ...` where WORD is no keyword is almost always a misspelt item
/// keyword (`bdy rotor {`), whatever token the grammar tripped on after it.
fn unknown_item(source: &str, at: usize) -> Option<Diagnostic> {
    let line_start = source[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = &source[line_start..];
    let indent = line.len() - line.trim_start_matches([' ', '\t']).len();
    let word = token_at(source, line_start + indent);
    let after = &line[indent + word.len()..];
    let followed_by_name = after.starts_with([' ', '\t'])
        && after
            .trim_start()
            .starts_with(|c: char| c.is_ascii_alphabetic() || c == '_');
    let is_word = word.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_');
    if indent > 0
        || !is_word
        || !followed_by_name
        || ItemKind::from_keyword(word).is_some()
        || ["disk", "section"].contains(&word)
    {
        return None;
    }
    let hint = nearest(word, ItemKind::ALL.iter().map(|k| k.keyword()))
        .map(|k| format!("did you mean `{k}`?"))
        .unwrap_or_else(|| format!("items start with one of: {}", keyword_list()));
    let span = Span::new(line_start + indent, line_start + indent + word.len());
    Some(
        Diagnostic::error(
            codes::UNKNOWN_ITEM,
            format!("unknown item `{word}`"),
            span,
            "not an item keyword",
        )
        .with_hint(hint),
    )
}

fn expected_list(error: &pest::error::Error<Rule>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut push = |s: String| {
        if !out.contains(&s) {
            out.push(s);
        }
    };
    if let pest::error::ErrorVariant::ParsingError { positives, .. } = &error.variant {
        for rule in positives {
            if let Some(d) = describe(*rule) {
                push(d.to_string());
            }
        }
    }
    if let Some(attempts) = error.parse_attempts() {
        for token in attempts.expected_tokens() {
            let token = token.to_string();
            if !token.is_empty() && token.chars().all(|c| "=(){}[],@".contains(c)) {
                push(format!("`{token}`"));
            }
        }
    }
    // An expression or an operator says it all; the brackets that could start one are noise.
    if out
        .iter()
        .any(|e| e == "an expression" || e == "an operator")
    {
        out.retain(|e| !matches!(e.as_str(), "a name" | "`(`" | "`[`" | "`@`"));
    }
    out
}

/// What a rule means to a user, or `None` for rules that would only add noise.
fn describe(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::expr | Rule::number | Rule::call | Rule::vector | Rule::paren | Rule::neg => {
            "an expression"
        }
        Rule::ident => "a name",
        Rule::block => "`{`",
        Rule::field | Rule::section_entry | Rule::disk_entry => "a field",
        Rule::args | Rule::arg => "an argument",
        Rule::EOI => "an item",
        Rule::at | Rule::add | Rule::sub | Rule::mul | Rule::div | Rule::pow => "an operator",
        Rule::kw_on => "`on`",
        r if format!("{r:?}").starts_with("kw_") || format!("{r:?}").ends_with("_item") => {
            "an item"
        }
        _ => return None,
    })
}

/// The word, number or single character at `at`.
fn token_at(source: &str, at: usize) -> &str {
    let rest = &source[at.min(source.len())..];
    let Some(first) = rest.chars().next() else {
        return "";
    };
    let len = if first.is_ascii_alphanumeric() || first == '_' || first == '.' {
        rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.'))
            .unwrap_or(rest.len())
    } else {
        first.len_utf8()
    };
    &rest[..len]
}

fn keyword_list() -> String {
    ItemKind::ALL
        .iter()
        .map(|k| k.keyword())
        .collect::<Vec<_>>()
        .join(", ")
}

fn join_or(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// The candidate closest to `word` by edit distance, if it is close enough to be a likely typo.
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|&(d, c)| d <= (c.len().max(word.len()) / 3).max(1))
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

static PRATT: LazyLock<PrattParser<Rule>> = LazyLock::new(|| {
    PrattParser::new()
        .op(Op::infix(Rule::at, Assoc::Left))
        .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
        .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
        .op(Op::prefix(Rule::neg))
        .op(Op::infix(Rule::pow, Assoc::Right))
        .op(Op::postfix(Rule::member) | Op::postfix(Rule::index))
});

/// Builds AST nodes from pest pairs; spans are shifted by `offset` (the start of the parsed
/// stretch in the file).
struct Builder<'s> {
    /// The whole file (for doc comments).
    source: &'s str,
    offset: usize,
    diagnostics: RefCell<Vec<Diagnostic>>,
}

impl Builder<'_> {
    fn span(&self, pair: &Pair<'_, Rule>) -> Span {
        let s = pair.as_span();
        Span::new(s.start(), s.end()).shifted(self.offset)
    }

    fn ident(&self, pair: Pair<'_, Rule>) -> Ident {
        Ident {
            text: pair.as_str().to_string(),
            span: self.span(&pair),
        }
    }

    fn item(&self, pair: Pair<'_, Rule>) -> Item {
        let span = self.span(&pair);
        let kind = match pair.as_rule() {
            Rule::model_item => ItemKind::Model,
            Rule::param_item => ItemKind::Param,
            Rule::const_item => ItemKind::Const,
            Rule::material_item => ItemKind::Material,
            Rule::gravity_item => ItemKind::Gravity,
            Rule::body_item => ItemKind::Body,
            Rule::frame_item => ItemKind::Frame,
            Rule::signal_item => ItemKind::Signal,
            Rule::joint_item => ItemKind::Joint,
            Rule::beam_item => ItemKind::Beam,
            Rule::shaft_item => ItemKind::Shaft,
            Rule::transfer_item => ItemKind::Transfer,
            Rule::bearing_item => ItemKind::Bearing,
            Rule::mount_item => ItemKind::Mount,
            Rule::touchdown_item => ItemKind::Touchdown,
            Rule::force_item => ItemKind::Force,
            Rule::torque_item => ItemKind::Torque,
            Rule::unbalance_item => ItemKind::Unbalance,
            Rule::output_item => ItemKind::Output,
            other => unreachable!("the grammar makes only items here, not {other:?}"),
        };
        let mut inner = pair.into_inner();
        let keyword_span = inner.next().map(|k| self.span(&k)).unwrap_or(span);
        let mut item = Item {
            kind,
            name: None,
            ports: Vec::new(),
            on: None,
            value: None,
            block: None,
            doc: doc_above(self.source, span.start),
            keyword_span,
            span,
        };
        let mut after_on = false;
        for part in inner {
            match part.as_rule() {
                Rule::ident => item.name = Some(self.ident(part)),
                Rule::args => item.ports = self.args(part),
                Rule::kw_on => after_on = true,
                Rule::expr if after_on && item.on.is_none() => item.on = Some(self.expr(part)),
                Rule::expr => item.value = Some(self.expr(part)),
                Rule::block => item.block = Some(self.block(part)),
                other => unreachable!("unexpected {other:?} in an item"),
            }
        }
        item
    }

    fn block(&self, pair: Pair<'_, Rule>) -> Block {
        let span = self.span(&pair);
        let entries = pair.into_inner().map(|e| self.entry(e)).collect();
        Block { entries, span }
    }

    fn entry(&self, pair: Pair<'_, Rule>) -> Entry {
        let span = self.span(&pair);
        let rule = pair.as_rule();
        let mut inner = pair.into_inner();
        match rule {
            Rule::field => {
                let (name, value) = (inner.next(), inner.next());
                match (name, value) {
                    (Some(n), Some(v)) => Entry::Field(Field {
                        name: self.ident(n),
                        value: self.expr(v),
                        span,
                    }),
                    _ => unreachable!("a field is a name and a value"),
                }
            }
            Rule::section_entry => {
                let block = inner
                    .find(|p| p.as_rule() == Rule::block)
                    .map(|b| self.block(b));
                Entry::Section {
                    block: block.unwrap_or(Block {
                        entries: Vec::new(),
                        span,
                    }),
                    span,
                }
            }
            Rule::disk_entry => {
                let mut name = None;
                let mut at = None;
                let mut block = None;
                for p in inner {
                    match p.as_rule() {
                        Rule::ident => name = Some(self.ident(p)),
                        Rule::expr => at = Some(self.expr(p)),
                        Rule::block => block = Some(self.block(p)),
                        _ => {}
                    }
                }
                match (name, at, block) {
                    (Some(name), Some(at), Some(block)) => Entry::Disk {
                        name,
                        at,
                        block,
                        span,
                    },
                    _ => unreachable!("a disk is a name, a position and a block"),
                }
            }
            other => unreachable!("unexpected {other:?} in a block"),
        }
    }

    fn args(&self, pair: Pair<'_, Rule>) -> Vec<Arg> {
        pair.into_inner()
            .map(|arg| {
                let mut name = None;
                let mut value = None;
                for p in arg.into_inner() {
                    match p.as_rule() {
                        Rule::ident => name = Some(self.ident(p)),
                        _ => value = Some(self.expr(p)),
                    }
                }
                let value = value.unwrap_or_else(|| unreachable!("an argument has a value"));
                Arg { name, value }
            })
            .collect()
    }

    fn expr(&self, pair: Pair<'_, Rule>) -> Expr {
        PRATT
            .map_primary(|p| self.primary(p))
            .map_prefix(|op, rhs| {
                let span = self.span(&op).to(rhs.span);
                Expr {
                    kind: ExprKind::Neg(Box::new(rhs)),
                    span,
                }
            })
            .map_postfix(|lhs, op| {
                let span = lhs.span.to(self.span(&op));
                let kind = match op.as_rule() {
                    Rule::member => {
                        let member = op.into_inner().next().map(|m| self.ident(m));
                        ExprKind::Member {
                            base: Box::new(lhs),
                            member: member.unwrap_or_else(|| unreachable!()),
                        }
                    }
                    _ => {
                        let index = op.into_inner().next().map(|i| self.expr(i));
                        ExprKind::Index {
                            base: Box::new(lhs),
                            index: Box::new(index.unwrap_or_else(|| unreachable!())),
                        }
                    }
                };
                Expr { kind, span }
            })
            .map_infix(|lhs, op, rhs| {
                let op = match op.as_rule() {
                    Rule::at => BinOp::At,
                    Rule::add => BinOp::Add,
                    Rule::sub => BinOp::Sub,
                    Rule::mul => BinOp::Mul,
                    Rule::div => BinOp::Div,
                    _ => BinOp::Pow,
                };
                let span = lhs.span.to(rhs.span);
                Expr {
                    kind: ExprKind::Binary {
                        op,
                        lhs: Box::new(lhs),
                        rhs: Box::new(rhs),
                    },
                    span,
                }
            })
            .parse(pair.into_inner())
    }

    fn primary(&self, pair: Pair<'_, Rule>) -> Expr {
        let span = self.span(&pair);
        let kind = match pair.as_rule() {
            Rule::number => {
                let value: f64 = pair.as_str().parse().unwrap_or(f64::INFINITY);
                let text = pair.as_str();
                // A literal with a nonzero digit before its exponent that reads as zero or as a
                // subnormal has lost its value (`1e-99999` is 0).
                let mantissa = text.split(['e', 'E']).next().unwrap_or(text);
                let nonzero = mantissa.bytes().any(|b| (b'1'..=b'9').contains(&b));
                if !value.is_finite() {
                    self.diagnostics.borrow_mut().push(Diagnostic::error(
                        codes::BAD_NUMBER,
                        format!("`{text}` is too large for a 64-bit float"),
                        span,
                        "out of range",
                    ));
                } else if nonzero && value.abs() < f64::MIN_POSITIVE {
                    self.diagnostics.borrow_mut().push(
                        Diagnostic::error(
                            codes::BAD_NUMBER,
                            match value {
                                0.0 => format!("`{text}` is too small for a 64-bit float: it would be 0"),
                                _ => format!("`{text}` is too small for a 64-bit float: it would lose its precision ({value:e})"),
                            },
                            span,
                            "out of range",
                        )
                        .with_hint("the smallest normal 64-bit float is about 2.2e-308; write 0 if you mean zero"),
                    );
                }
                ExprKind::Number(value)
            }
            Rule::ident => ExprKind::Name(self.ident(pair)),
            Rule::string => {
                let quoted = pair.as_str();
                ExprKind::Text(quoted[1..quoted.len() - 1].to_string())
            }
            Rule::paren => {
                let inner = pair.into_inner().next().map(|e| self.expr(e));
                return inner.unwrap_or_else(|| unreachable!("parentheses hold an expression"));
            }
            Rule::vector => ExprKind::Vector(pair.into_inner().map(|e| self.expr(e)).collect()),
            Rule::call => {
                let mut inner = pair.into_inner();
                let func = inner
                    .next()
                    .map(|f| self.ident(f))
                    .unwrap_or_else(|| unreachable!());
                let args = inner.next().map(|a| self.args(a)).unwrap_or_default();
                ExprKind::Call { func, args }
            }
            other => unreachable!("unexpected {other:?} as a primary"),
        };
        Expr { kind, span }
    }
}
