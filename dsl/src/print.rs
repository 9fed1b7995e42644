//! The pretty printer: a [`File`] back to `.mbd` text that parses to an equal tree.
//!
//! Comments are not part of the tree and do not survive, but doc comments (`///`, an item's
//! `doc`) do. Parentheses are written only where
//! precedence needs them; numbers are written in the shortest form that reads back to the same
//! `f64`.

use std::fmt::Write as _;

use crate::ast::{Arg, BinOp, Block, Entry, Expr, ExprKind, File, Item};

/// Prints a whole file, one item per line, a blank line where the kind of item changes.
pub fn print_file(file: &File) -> String {
    let mut out = String::new();
    let mut previous = None;
    for item in &file.items {
        if previous.is_some_and(|k| k != item.kind) || item.block.is_some() && previous.is_some() {
            out.push('\n');
        }
        print_item(&mut out, item);
        previous = Some(item.kind);
    }
    out
}

fn print_item(out: &mut String, item: &Item) {
    if !item.doc.is_empty() {
        for line in item.doc.split('\n') {
            match line {
                "" => out.push_str("///\n"),
                text => {
                    let _ = writeln!(out, "/// {text}");
                }
            }
        }
    }
    out.push_str(item.kind.keyword());
    if let Some(name) = &item.name {
        out.push(' ');
        out.push_str(&name.text);
    }
    if !item.ports.is_empty() {
        out.push('(');
        out.push_str(&print_args(&item.ports));
        out.push(')');
    }
    if let Some(on) = &item.on {
        let _ = write!(out, " on {}", print_expr(on));
    }
    if let Some(value) = &item.value {
        let sep = if item.name.is_some() { " = " } else { " " };
        let _ = write!(out, "{sep}{}", print_expr(value));
    }
    if let Some(block) = &item.block {
        out.push(' ');
        print_block(out, block, 0);
    }
    out.push('\n');
}

fn print_block(out: &mut String, block: &Block, depth: usize) {
    if block.entries.is_empty() {
        out.push_str("{}");
        return;
    }
    out.push_str("{\n");
    let indent = "  ".repeat(depth + 1);
    for entry in &block.entries {
        out.push_str(&indent);
        match entry {
            Entry::Field(f) => {
                let _ = write!(out, "{} = {}", f.name.text, print_expr(&f.value));
            }
            Entry::Section { block, .. } => {
                out.push_str("section ");
                print_block(out, block, depth + 1);
            }
            Entry::Disk {
                name, at, block, ..
            } => {
                let _ = write!(out, "disk {} @ {} ", name.text, print_expr(at));
                print_block(out, block, depth + 1);
            }
        }
        out.push('\n');
    }
    out.push_str(&"  ".repeat(depth));
    out.push('}');
}

fn print_args(args: &[Arg]) -> String {
    let parts: Vec<String> = args
        .iter()
        .map(|a| match &a.name {
            Some(n) => format!("{} = {}", n.text, print_expr(&a.value)),
            None => print_expr(&a.value),
        })
        .collect();
    parts.join(", ")
}

/// Binding strength: `@` 1, `+ -` 2, `* /` 3, unary `-` 4, `^` 5, postfix and atoms 6.
fn precedence(expr: &Expr) -> u8 {
    match &expr.kind {
        ExprKind::Binary { op, .. } => match op {
            BinOp::At => 1,
            BinOp::Add | BinOp::Sub => 2,
            BinOp::Mul | BinOp::Div => 3,
            BinOp::Pow => 5,
        },
        ExprKind::Neg(_) => 4,
        _ => 6,
    }
}

/// Prints one expression.
pub fn print_expr(expr: &Expr) -> String {
    match &expr.kind {
        ExprKind::Number(v) => print_number(*v),
        ExprKind::Text(t) => format!("\"{t}\""),
        ExprKind::Name(n) => n.text.clone(),
        ExprKind::Neg(e) => {
            if precedence(e) < 4 || matches!(e.kind, ExprKind::Neg(_)) {
                format!("-({})", print_expr(e))
            } else {
                format!("-{}", print_expr(e))
            }
        }
        ExprKind::Binary { op, lhs, rhs } => {
            let p = precedence(expr);
            let (left_paren, right_paren) = if *op == BinOp::Pow {
                (precedence(lhs) <= p, precedence(rhs) < p)
            } else {
                (precedence(lhs) < p, precedence(rhs) <= p)
            };
            let l = paren_if(left_paren, print_expr(lhs));
            let r = paren_if(right_paren, print_expr(rhs));
            if *op == BinOp::Pow {
                format!("{l}^{r}")
            } else {
                format!("{l} {} {r}", op.symbol())
            }
        }
        ExprKind::Call { func, args } => format!("{}({})", func.text, print_args(args)),
        ExprKind::Vector(items) => {
            let parts: Vec<String> = items.iter().map(print_expr).collect();
            format!("[{}]", parts.join(", "))
        }
        ExprKind::Member { base, member } => format!("{}.{}", postfix_base(base), member.text),
        ExprKind::Index { base, index } => format!("{}[{}]", postfix_base(base), print_expr(index)),
    }
}

fn postfix_base(base: &Expr) -> String {
    let text = print_expr(base);
    paren_if(
        precedence(base) < 6 || matches!(base.kind, ExprKind::Number(_)),
        text,
    )
}

fn paren_if(cond: bool, text: String) -> String {
    if cond { format!("({text})") } else { text }
}

/// The shortest text that parses back to `v`: plain for ordinary magnitudes, `1.5e-7` style
/// for very large or small ones.
pub fn print_number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
