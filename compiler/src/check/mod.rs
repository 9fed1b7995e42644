//! The `check` stage: types, variability, required fields and physically impossible values.
//!
//! [`check`] walks every item once. Expressions are typed and, where known at compile time,
//! evaluated (the `eval` module); params count at their defaults, so a default that makes the model
//! impossible is reported here rather than as a failed run. All errors of a file are reported.

mod eval;
mod fields;
mod functions;
mod items;
mod rules;
mod signal;
pub mod value;

use std::collections::BTreeSet;

use mbd_dsl::ast::{Block, Entry, Field, File, Ident, Item, ItemKind};
use mbd_dsl::{Diagnostic, Span};

use crate::diagnostics::codes;
use crate::model::{
    Bearing, CheckedModel, Joint, Link, Load, Param, Shaft, Signal, Summary, Touchdown,
};
use crate::resolve::{Symbol, Symbols};
pub use fields::{DISK, ELEMENT_KINDS, FieldSpec, SECTION, SIGNAL_KINDS, fields_of};
pub use functions::{FUNCTIONS, Function};
use value::{Ty, Val, Variability};

/// Checks a resolved file. Returns the checked model when there is no error; the diagnostics
/// (errors and warnings, in source order) either way. A signal's record file is read
/// relative to `dir`, the model file's directory.
pub fn check(
    text: &str,
    file: &File,
    symbols: &Symbols,
    dir: &std::path::Path,
) -> (Option<CheckedModel>, Vec<Diagnostic>) {
    let mut checker = Checker::new(file, symbols, dir);
    let name = checker.model_header();
    let mut out = Output::default();
    let mut counts = std::collections::BTreeMap::new();
    for (i, item) in file.items.iter().enumerate() {
        let index = counts.entry(item.kind).or_insert(0usize);
        checker.item(i, item, *index, &mut out);
        *index += 1;
    }
    checker.redundant_joints(&out.joints);
    checker.warn_unused();
    let mut diagnostics = checker.diagnostics;
    diagnostics.sort_by_key(|d| (d.span().start, d.is_error()));
    let has_error = diagnostics.iter().any(Diagnostic::is_error);
    let (Some(name), false) = (name, has_error) else {
        return (None, diagnostics);
    };
    let shafts: Vec<Shaft> = checker
        .shafts
        .iter()
        .filter_map(|g| {
            if let Lazy::Done(s) = g {
                Some(s.clone())
            } else {
                None
            }
        })
        .collect();
    let summary = summarise(file, &shafts, &out);
    let model = CheckedModel {
        name,
        file: file.clone(),
        symbols: symbols.clone(),
        params: out.params,
        shafts,
        joints: out.joints,
        links: out.links,
        bearings: out.bearings,
        touchdowns: out.touchdowns,
        signals: out.signals,
        loads: out.loads,
        summary,
        warnings: diagnostics.clone(),
        ruled: checker.ruled,
        lines: crate::model::Lines::of(text),
    };
    (Some(model), diagnostics)
}

/// What checking collects for the checked model.
#[derive(Default)]
struct Output {
    params: Vec<Param>,
    joints: Vec<Joint>,
    links: Vec<Link>,
    bearings: Vec<Bearing>,
    touchdowns: Vec<Touchdown>,
    signals: Vec<Signal>,
    loads: Vec<Load>,
}

fn summarise(file: &File, shafts: &[Shaft], out: &Output) -> Summary {
    let declared = file
        .items
        .iter()
        .filter(|i| i.kind == ItemKind::Body)
        .count();
    let nodes: usize = shafts.iter().map(|s| s.nodes.len()).sum();
    let elements: usize = shafts.iter().map(|s| s.nodes.len().saturating_sub(1)).sum();
    let bodies = declared + nodes;
    let beams = out
        .links
        .iter()
        .filter(|l| l.kind == ItemKind::Beam)
        .count()
        + elements;
    let tf_states = out.bearings.iter().map(|b| b.states).sum();
    let constraints = bodies + out.joints.iter().map(|j| j.kind.equations()).sum::<usize>();
    Summary {
        bodies,
        beams,
        bearings: out.bearings.len(),
        tf_states,
        constraints,
        // Each bearing adds its control signal to its loop's states (and its faults' hold or
        // coil currents), each race its spin.
        unknowns: 14 * bodies
            + 2 * constraints
            + tf_states
            + out.bearings.len()
            + out
                .bearings
                .iter()
                .map(|b| b.faults.unknowns(b.law))
                .sum::<usize>()
            + out.touchdowns.iter().filter(|t| t.race).count(),
    }
}

/// A value computed on first use, with cycle detection.
#[derive(Clone, Debug)]
enum Lazy<T> {
    Pending,
    Visiting,
    Done(T),
    Failed,
}

/// The checker's state while it walks a file.
pub(crate) struct Checker<'a> {
    file: &'a File,
    symbols: &'a Symbols,
    diagnostics: Vec<Diagnostic>,
    /// Defaults of params, by param index.
    params: Vec<Lazy<f64>>,
    /// Values of consts and transfer functions, by item index in the file.
    definitions: Vec<Lazy<Val>>,
    /// Shaft geometry, by shaft index.
    shafts: Vec<Lazy<Shaft>>,
    /// Items (by file index) that some expression refers to.
    used: BTreeSet<usize>,
    /// The ruled values that depend on params, for run time.
    ruled: Vec<crate::model::RuledValue>,
    /// The model file's directory: where signals' record files are.
    dir: &'a std::path::Path,
}

impl<'a> Checker<'a> {
    fn new(file: &'a File, symbols: &'a Symbols, dir: &'a std::path::Path) -> Self {
        let count = |k| file.items.iter().filter(|i| i.kind == k).count();
        Checker {
            file,
            symbols,
            diagnostics: Vec::new(),
            params: vec![Lazy::Pending; count(ItemKind::Param)],
            definitions: vec![Lazy::Pending; file.items.len()],
            shafts: vec![Lazy::Pending; count(ItemKind::Shaft)],
            used: BTreeSet::new(),
            ruled: Vec::new(),
            dir,
        }
    }

    /// The model's name: the file must start with exactly one `model NAME`.
    fn model_header(&mut self) -> Option<String> {
        let headers: Vec<&Item> = self
            .file
            .items
            .iter()
            .filter(|i| i.kind == ItemKind::Model)
            .collect();
        match headers.as_slice() {
            [] => {
                let span = self
                    .file
                    .items
                    .first()
                    .map_or(Span::default(), |i| i.keyword_span);
                self.fail(
                    Diagnostic::error(
                        codes::MODEL_HEADER,
                        "the file has no `model` line",
                        span,
                        "expected `model NAME` before this",
                    )
                    .with_hint("start the file with `model NAME`"),
                )
            }
            [first, rest @ ..] => {
                for extra in rest {
                    self.diagnostics.push(
                        Diagnostic::error(
                            codes::MODEL_HEADER,
                            "a file holds one model",
                            extra.span,
                            "second `model` line",
                        )
                        .with_label(first.span, "the model starts here"),
                    );
                }
                if !std::ptr::eq(*first, &self.file.items[0]) {
                    self.diagnostics.push(
                        Diagnostic::error(
                            codes::MODEL_HEADER,
                            "`model NAME` must come first",
                            first.span,
                            "not the first item",
                        )
                        .with_hint("move this line to the top of the file"),
                    );
                }
                first.name.as_ref().map(|n| n.text.clone())
            }
        }
    }

    /// The default of a param, evaluated on first use.
    fn param(&mut self, index: usize, item: usize) -> Option<f64> {
        self.used.insert(item);
        match self.params[index] {
            Lazy::Done(v) => return Some(v),
            Lazy::Failed => return None,
            Lazy::Visiting => return self.cycle(item),
            Lazy::Pending => {}
        }
        self.params[index] = Lazy::Visiting;
        let value = self.param_default(&self.file.items[item]);
        self.params[index] = value.map_or(Lazy::Failed, Lazy::Done);
        value
    }

    fn param_default(&mut self, item: &Item) -> Option<f64> {
        let e = item.value.as_ref()?;
        let v = self.eval(e)?;
        if v.ty != Ty::Scalar {
            return self.fail(
                eval::type_error(e, "a scalar", &v)
                    .with_hint("a param is one number; use a const for vectors"),
            );
        }
        if v.var != Variability::Constant {
            let msg = format!(
                "a param's default must be a constant, but this is {}",
                v.var.describe()
            );
            return self.fail(
                Diagnostic::error(codes::VARIABILITY, msg, e.span, "not constant")
                    .with_hint("defaults may use numbers, consts and pi"),
            );
        }
        v.as_scalar()
    }

    /// The value of a const or transfer item, evaluated on first use.
    fn definition(
        &mut self,
        kind: ItemKind,
        _index: usize,
        item: usize,
        _id: &Ident,
    ) -> Option<Val> {
        self.used.insert(item);
        match &self.definitions[item] {
            Lazy::Done(v) => return Some(v.clone()),
            Lazy::Failed => return None,
            Lazy::Visiting => return self.cycle(item),
            Lazy::Pending => {}
        }
        self.definitions[item] = Lazy::Visiting;
        let value = match kind {
            ItemKind::Transfer => self.transfer_value(&self.file.items[item]),
            _ => self.const_value(&self.file.items[item]),
        };
        self.definitions[item] = value.clone().map_or(Lazy::Failed, Lazy::Done);
        value
    }

    fn cycle<T>(&mut self, item: usize) -> Option<T> {
        let it = &self.file.items[item];
        let name = it.name.as_ref().map_or("", |n| n.text.as_str());
        let span = it.name.as_ref().map_or(it.span, |n| n.span);
        self.definitions[item] = Lazy::Failed;
        self.fail(Diagnostic::error(
            codes::CYCLE,
            format!("`{name}` is defined in terms of itself"),
            span,
            "this definition refers back to itself",
        ))
    }

    /// Collects a block's fields, reporting unknown, duplicate and misplaced entries.
    fn fields<'b>(
        &mut self,
        what: &str,
        specs: &'static [FieldSpec],
        block: Option<&'b Block>,
        allow_entries: bool,
    ) -> Vec<&'b Field> {
        let mut seen: Vec<&'b Field> = Vec::new();
        for entry in block.iter().flat_map(|b| &b.entries) {
            let f = match entry {
                Entry::Field(f) => f,
                _ if allow_entries => continue,
                other => {
                    let entry = if matches!(other, Entry::Section { .. }) {
                        "section"
                    } else {
                        "disk"
                    };
                    let msg = format!("`{entry}` entries belong in a shaft, not in a {what}");
                    self.diagnostics.push(Diagnostic::error(
                        codes::MISPLACED_ENTRY,
                        msg,
                        other.span(),
                        "not allowed here",
                    ));
                    continue;
                }
            };
            if !specs.iter().any(|s| s.name == f.name.text) {
                let names: Vec<&str> = specs.iter().map(|s| s.name).collect();
                let mut d = Diagnostic::error(
                    codes::UNKNOWN_FIELD,
                    format!("a {what} has no field `{}`", f.name.text),
                    f.name.span,
                    "unknown field",
                );
                d = match mbd_dsl::nearest(&f.name.text, names.iter().copied()) {
                    Some(n) => d.with_hint(format!("did you mean `{n}`?")),
                    None => d.with_hint(format!("its fields are: {}", names.join(", "))),
                };
                self.diagnostics.push(d);
                continue;
            }
            if let Some(first) = seen.iter().find(|s| s.name.text == f.name.text) {
                self.diagnostics.push(
                    Diagnostic::error(
                        codes::DUPLICATE_FIELD,
                        format!("field `{}` is given twice", f.name.text),
                        f.name.span,
                        "given again here",
                    )
                    .with_label(first.name.span, "first given here"),
                );
                continue;
            }
            seen.push(f);
        }
        seen
    }

    /// The value of field `name` (as `spec` says: types, variability, required), or `None`
    /// when it is absent or wrong (wrong and missing required ones are reported).
    fn field(
        &mut self,
        what: &str,
        specs: &'static [FieldSpec],
        fields: &[&Field],
        name: &str,
        at: Span,
    ) -> Option<Val> {
        let spec = specs
            .iter()
            .find(|s| s.name == name)
            .unwrap_or_else(|| unreachable!("no field spec {name} for a {what}"));
        let Some(f) = fields.iter().find(|f| f.name.text == name) else {
            if spec.required {
                let msg = format!("a {what} needs `{name}`");
                let hint = format!("add `{name} = ...` ({})", spec.doc);
                self.diagnostics.push(
                    Diagnostic::error(codes::MISSING_FIELD, msg, at, format!("`{name}` missing"))
                        .with_hint(hint),
                );
            }
            return None;
        };
        self.expect(&f.value, spec.tys, spec.var, &format!("`{name}`"))
    }

    /// Evaluates `e` and checks that it has one of `tys` and varies at most as `var`.
    fn expect(
        &mut self,
        e: &mbd_dsl::ast::Expr,
        tys: &[Ty],
        var: Variability,
        what: &str,
    ) -> Option<Val> {
        let v = self.eval(e)?;
        if !tys.contains(&v.ty) {
            let wanted: Vec<&str> = tys.iter().map(|t| t.describe()).collect();
            return self.fail(eval::type_error(e, &wanted.join(" or "), &v));
        }
        if v.var > var {
            let msg = format!(
                "{what} must be {} at most, but this is {}",
                var.describe(),
                v.var.describe()
            );
            let hint = match var {
                Variability::Constant => "use numbers and consts only",
                Variability::Param => "it may use params, not time or the state",
                Variability::Time => "it may use params and `t`, not the state",
                Variability::State => "",
            };
            return self.fail(
                Diagnostic::error(codes::VARIABILITY, msg, e.span, "varies too much")
                    .with_hint(hint),
            );
        }
        Some(v)
    }

    /// Warns of params, consts and transfer functions that nothing uses (except those whose
    /// own definition is already an error: one report per mistake).
    fn warn_unused(&mut self) {
        let mut param_index = 0;
        for (i, item) in self.file.items.iter().enumerate() {
            let failed = match item.kind {
                ItemKind::Param => {
                    param_index += 1;
                    matches!(self.params[param_index - 1], Lazy::Failed)
                }
                _ => matches!(self.definitions[i], Lazy::Failed),
            };
            // A name that did not resolve to this item (a duplicate, a built-in) is reported already.
            let declared = |n: &Ident| matches!(self.symbols.get(&n.text), Some(Symbol::Item { item, .. }) if item == i);
            let Some(name) = item.name.as_ref().filter(|n| !failed && declared(n)) else {
                continue;
            };
            let (code, what) = match item.kind {
                ItemKind::Param => (codes::UNUSED_PARAM, "param"),
                ItemKind::Const => (codes::UNUSED_ITEM, "const"),
                ItemKind::Transfer => (codes::UNUSED_ITEM, "transfer function"),
                _ => continue,
            };
            if !self.used.contains(&i) {
                self.diagnostics.push(
                    Diagnostic::warning(
                        code,
                        format!("{what} `{}` is never used", name.text),
                        name.span,
                        "declared here",
                    )
                    .with_hint("remove it, or use it where it was meant to go"),
                );
            }
        }
    }
}
