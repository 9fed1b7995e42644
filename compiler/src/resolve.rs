//! Name resolution: every item name in one namespace, duplicates and reserved names reported.

use std::collections::BTreeMap;

use mbd_dsl::ast::{Entry, File, ItemKind};
use mbd_dsl::{Diagnostic, Span};

use crate::diagnostics::codes;

/// Names every model has without declaring them.
pub const BUILTIN_NAMES: &[(&str, &str)] = &[
    ("ground", "the fixed global frame"),
    ("t", "time, s"),
    ("s", "the Laplace variable of transfer functions"),
    ("pi", "3.14159..."),
];

/// What a name refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Symbol {
    /// An item: its kind, its index among the items of that kind, its index in the file.
    Item {
        /// The kind.
        kind: ItemKind,
        /// Index among items of the same kind, in source order.
        index: usize,
        /// Index in `File::items`.
        item: usize,
    },
    /// A disk of a shaft: the shaft's index and the disk's index in it.
    Disk {
        /// Index among shafts.
        shaft: usize,
        /// Index among the shaft's disks.
        disk: usize,
    },
}

/// Every declared name with its symbol and where it was declared.
#[derive(Clone, Debug, Default)]
pub struct Symbols {
    map: BTreeMap<String, (Symbol, Span)>,
}

impl Symbols {
    /// What `name` refers to.
    pub fn get(&self, name: &str) -> Option<Symbol> {
        self.map.get(name).map(|(s, _)| *s)
    }

    /// Every declared name, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.map.keys().map(String::as_str)
    }
}

/// Collects the names of a file. Duplicates and reserved names are reported; the first
/// declaration of a name wins.
pub fn resolve(file: &File, diagnostics: &mut Vec<Diagnostic>) -> Symbols {
    let mut symbols = Symbols::default();
    let mut counts: BTreeMap<ItemKind, usize> = BTreeMap::new();
    let mut declare = |name: &mbd_dsl::ast::Ident,
                       symbol: Symbol,
                       diagnostics: &mut Vec<Diagnostic>| {
        if let Some((_, what)) = BUILTIN_NAMES.iter().find(|(n, _)| *n == name.text) {
            diagnostics.push(
                Diagnostic::error(
                    codes::RESERVED_NAME,
                    format!("`{}` is a built-in name", name.text),
                    name.span,
                    what.to_string(),
                )
                .with_hint("choose another name"),
            );
            return;
        }
        if let Some((_, first)) = symbols.map.get(&name.text) {
            diagnostics.push(
                Diagnostic::error(
                    codes::DUPLICATE_NAME,
                    format!("`{}` is declared twice", name.text),
                    name.span,
                    "declared again here",
                )
                .with_label(*first, "first declared here")
                .with_hint("every item, disk and param shares one namespace: rename one of them"),
            );
            return;
        }
        symbols.map.insert(name.text.clone(), (symbol, name.span));
    };
    for (item_index, item) in file.items.iter().enumerate() {
        let count = counts.entry(item.kind).or_default();
        let index = *count;
        *count += 1;
        if item.kind == ItemKind::Model {
            continue;
        }
        if let Some(name) = &item.name {
            declare(
                name,
                Symbol::Item {
                    kind: item.kind,
                    index,
                    item: item_index,
                },
                diagnostics,
            );
        }
        if item.kind == ItemKind::Shaft {
            let disks = item
                .block
                .iter()
                .flat_map(|b| &b.entries)
                .filter_map(|e| match e {
                    Entry::Disk { name, .. } => Some(name),
                    _ => None,
                });
            for (disk, name) in disks.enumerate() {
                declare(name, Symbol::Disk { shaft: index, disk }, diagnostics);
            }
        }
    }
    symbols
}
