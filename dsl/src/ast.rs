//! The syntax tree of a `.mbd` file: what was written, with the span of every part.
//!
//! The tree is syntax only: names are not resolved and nothing here knows physics. Every item
//! has one [`Item`] shape; the grammar guarantees which of its parts are present for each
//! [`ItemKind`] (listed on the kind), and the compiler's `check` stage gives them meaning.

use crate::Span;

/// A parsed `.mbd` file: its items in source order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct File {
    /// Items in source order.
    pub items: Vec<Item>,
}

/// The kinds of item, one per keyword.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ItemKind {
    /// `model NAME`
    Model,
    /// `param NAME = EXPR`: a value that may change at run time.
    Param,
    /// `const NAME = EXPR`: a compile-time constant.
    Const,
    /// `material NAME { .. }`
    Material,
    /// `gravity EXPR`
    Gravity,
    /// `body NAME { .. }`
    Body,
    /// `frame NAME { .. }`: a frame with prescribed motion.
    Frame,
    /// `signal NAME = KIND { .. }`: a function of time the runtime realises (a sea state, a
    /// recorded motion).
    Signal,
    /// `joint NAME = KIND(ARGS)`
    Joint,
    /// `beam NAME(ARGS) { .. }`
    Beam,
    /// `shaft NAME { .. }` with `section` and `disk` entries.
    Shaft,
    /// `transfer NAME = EXPR`
    Transfer,
    /// `bearing NAME = KIND(ARGS) { .. }`
    Bearing,
    /// `mount NAME = KIND(ARGS) { .. }`
    Mount,
    /// `touchdown NAME = KIND(ARGS) { .. }`
    Touchdown,
    /// `force NAME on MARKER = EXPR`
    Force,
    /// `torque NAME on MARKER = EXPR`
    Torque,
    /// `unbalance NAME on MARKER { .. }`
    Unbalance,
    /// `output NAME = EXPR`
    Output,
}

impl ItemKind {
    /// Every kind, in the order of the language reference.
    pub const ALL: [ItemKind; 19] = [
        ItemKind::Model,
        ItemKind::Param,
        ItemKind::Const,
        ItemKind::Material,
        ItemKind::Gravity,
        ItemKind::Body,
        ItemKind::Frame,
        ItemKind::Signal,
        ItemKind::Joint,
        ItemKind::Beam,
        ItemKind::Shaft,
        ItemKind::Transfer,
        ItemKind::Bearing,
        ItemKind::Mount,
        ItemKind::Touchdown,
        ItemKind::Force,
        ItemKind::Torque,
        ItemKind::Unbalance,
        ItemKind::Output,
    ];

    /// The keyword that starts the item.
    pub fn keyword(self) -> &'static str {
        match self {
            ItemKind::Model => "model",
            ItemKind::Param => "param",
            ItemKind::Const => "const",
            ItemKind::Material => "material",
            ItemKind::Gravity => "gravity",
            ItemKind::Body => "body",
            ItemKind::Frame => "frame",
            ItemKind::Signal => "signal",
            ItemKind::Joint => "joint",
            ItemKind::Beam => "beam",
            ItemKind::Shaft => "shaft",
            ItemKind::Transfer => "transfer",
            ItemKind::Bearing => "bearing",
            ItemKind::Mount => "mount",
            ItemKind::Touchdown => "touchdown",
            ItemKind::Force => "force",
            ItemKind::Torque => "torque",
            ItemKind::Unbalance => "unbalance",
            ItemKind::Output => "output",
        }
    }

    /// The kind a keyword starts, if it is one.
    pub fn from_keyword(word: &str) -> Option<ItemKind> {
        ItemKind::ALL.into_iter().find(|k| k.keyword() == word)
    }
}

/// One item. Which parts are present depends on the kind:
///
/// | kind | `name` | `ports` | `on` | `value` | `block` |
/// |---|---|---|---|---|---|
/// | model | yes | | | | |
/// | param, output | yes | | | yes | optional |
/// | const, transfer | yes | | | yes | |
/// | gravity | | | | yes | |
/// | material, body, frame, shaft | yes | | | | yes |
/// | joint | yes | | | yes (a call) | |
/// | bearing, mount, touchdown | yes | | | yes (a call) | optional |
/// | signal | yes | | | yes (a kind's name) | optional |
/// | beam | yes | yes | | | yes |
/// | force, torque | yes | | yes | yes | |
/// | unbalance | yes | | yes | | yes |
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    /// What the keyword says the item is.
    pub kind: ItemKind,
    /// The item's name (absent only for `gravity`).
    pub name: Option<Ident>,
    /// The end markers of a beam, `beam NAME(A @ p, B @ q)`.
    pub ports: Vec<Arg>,
    /// The marker after `on`.
    pub on: Option<Expr>,
    /// The expression after `=` (after the keyword for `gravity`).
    pub value: Option<Expr>,
    /// The `{ .. }` block.
    pub block: Option<Block>,
    /// Its doc comment: the `///` lines right above it, each without the `///` and one space
    /// after it, joined by new lines (empty if none).
    pub doc: String,
    /// The keyword.
    pub keyword_span: Span,
    /// The whole item.
    pub span: Span,
}

/// A `{ .. }` block of fields and sub-blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// Entries in source order.
    pub entries: Vec<Entry>,
    /// From `{` to `}`.
    pub span: Span,
}

/// One entry of a block.
#[derive(Clone, Debug, PartialEq)]
pub enum Entry {
    /// `name = value`
    Field(Field),
    /// `section { .. }` (shafts).
    Section {
        /// The section's fields.
        block: Block,
        /// The whole entry.
        span: Span,
    },
    /// `disk NAME @ x { .. }` (shafts).
    Disk {
        /// The disk's name.
        name: Ident,
        /// Its axial position.
        at: Expr,
        /// Its fields.
        block: Block,
        /// The whole entry.
        span: Span,
    },
}

/// `name = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// The field's name.
    pub name: Ident,
    /// Its value.
    pub value: Expr,
    /// The whole field.
    pub span: Span,
}

/// A name as written.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Ident {
    /// The text.
    pub text: String,
    /// Where.
    pub span: Span,
}

/// A call argument: positional, or named as `name = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// The name of a named argument.
    pub name: Option<Ident>,
    /// The value.
    pub value: Expr,
}

/// An expression with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where.
    pub span: Span,
}

/// The forms of expression.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number literal.
    Number(f64),
    /// A text literal, `"rpm"` (without the quotes).
    Text(String),
    /// A name: a param, const, body, frame, transfer function, `t`, `s`, `pi`, ...
    Name(Ident),
    /// `-e`
    Neg(Box<Expr>),
    /// `lhs op rhs`
    Binary {
        /// The operator.
        op: BinOp,
        /// Left operand.
        lhs: Box<Expr>,
        /// Right operand.
        rhs: Box<Expr>,
    },
    /// `func(args)`
    Call {
        /// The function's name.
        func: Ident,
        /// Its arguments.
        args: Vec<Arg>,
    },
    /// `[a, b, c]`
    Vector(Vec<Expr>),
    /// `e.x`
    Member {
        /// The vector.
        base: Box<Expr>,
        /// The component's name.
        member: Ident,
    },
    /// `e[i]`
    Index {
        /// The indexed expression.
        base: Box<Expr>,
        /// The index.
        index: Box<Expr>,
    },
}

/// Binary operators, from the loosest binding to the tightest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `body @ point`: a marker.
    At,
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`, right-associative, binds tighter than unary minus: `-x^2 = -(x^2)`.
    Pow,
}

impl BinOp {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::At => "@",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
}

impl Item {
    /// The fields of the item's block (none without a block).
    pub fn fields(&self) -> impl Iterator<Item = &Field> {
        self.block.iter().flat_map(|b| b.fields())
    }
}

impl Block {
    /// The block's `name = value` entries.
    pub fn fields(&self) -> impl Iterator<Item = &Field> {
        self.entries.iter().filter_map(|e| match e {
            Entry::Field(f) => Some(f),
            _ => None,
        })
    }
}

impl Entry {
    /// The whole entry's span.
    pub fn span(&self) -> Span {
        match self {
            Entry::Field(f) => f.span,
            Entry::Section { span, .. } | Entry::Disk { span, .. } => *span,
        }
    }
}
