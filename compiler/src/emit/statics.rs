//! The contract's data ([`Layout`] and its [`Description`]) as Rust expressions that a
//! `static` holds: every list a borrowed `Cow` of a literal array, so that rustc stores the
//! tables as data instead of compiling code that builds them (the pump's layout built by
//! `vec!`s took 7 s of its release build; as static data it takes well under one).
//!
//! The expressions name the contract's types through `c::` (the contract) and `d::` (its
//! `description` module), which the generated module imports.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use mbd_contract::description::{
    self as d, Attachment, BearingLaw, BodyKind, BodyPart, ConstraintKind, JointKind, Level,
    SignalLaw, TouchdownKind, UnknownOf,
};
use mbd_contract::{Check, CscPattern, InstanceLayout, Layout, List, Rule, Src, Text};

use super::lit;

/// A value as the tokens of a constant expression that builds it.
pub(super) trait Static {
    fn tokens(&self) -> TokenStream;
}

impl Static for usize {
    fn tokens(&self) -> TokenStream {
        let l = Literal::usize_unsuffixed(*self);
        quote!(#l)
    }
}

impl Static for u32 {
    fn tokens(&self) -> TokenStream {
        let l = Literal::u32_unsuffixed(*self);
        quote!(#l)
    }
}

impl Static for u8 {
    fn tokens(&self) -> TokenStream {
        let l = Literal::u8_unsuffixed(*self);
        quote!(#l)
    }
}

impl Static for bool {
    fn tokens(&self) -> TokenStream {
        quote!(#self)
    }
}

impl Static for f64 {
    fn tokens(&self) -> TokenStream {
        lit(*self)
    }
}

impl Static for Text {
    fn tokens(&self) -> TokenStream {
        let s: &str = self;
        quote!(Cow::Borrowed(#s))
    }
}

impl<T: Static + Clone> Static for List<T> {
    fn tokens(&self) -> TokenStream {
        let items = self.iter().map(Static::tokens);
        quote!(Cow::Borrowed(&[#(#items),*]))
    }
}

impl<T: Static> Static for Option<T> {
    fn tokens(&self) -> TokenStream {
        match self {
            Some(x) => {
                let x = x.tokens();
                quote!(Some(#x))
            }
            None => quote!(None),
        }
    }
}

impl<A: Static, B: Static> Static for (A, B) {
    fn tokens(&self) -> TokenStream {
        let (a, b) = (self.0.tokens(), self.1.tokens());
        quote!((#a, #b))
    }
}

impl<T: Static, const N: usize> Static for [T; N] {
    fn tokens(&self) -> TokenStream {
        let items = self.iter().map(Static::tokens);
        quote!([#(#items),*])
    }
}

impl Static for std::ops::Range<usize> {
    fn tokens(&self) -> TokenStream {
        let (a, b) = (self.start.tokens(), self.end.tokens());
        quote!(#a..#b)
    }
}

/// `Static` for a struct of the contract: the struct literal of its fields.
macro_rules! struct_literal {
    ($module:ident :: $name:ident { $($field:ident),* $(,)? }) => {
        impl Static for $module::$name {
            fn tokens(&self) -> TokenStream {
                $(let $field = self.$field.tokens();)*
                quote!($module::$name { $($field: #$field),* })
            }
        }
    };
}

/// `Static` for a typed index of the description.
macro_rules! index {
    ($($name:ident),*) => {$(
        impl Static for d::$name {
            fn tokens(&self) -> TokenStream {
                let i = self.0.tokens();
                quote!(d::$name(#i))
            }
        }
    )*};
}

index!(
    ParamId,
    FrameId,
    BodyId,
    ShaftId,
    BearingId,
    ConstraintId,
    TouchdownId
);

struct_literal!(d::Param {
    name,
    default,
    unit,
    doc
});
struct_literal!(d::Frame { name, moving });
struct_literal!(d::Body {
    name,
    kind,
    unknowns,
    initial_spin
});
struct_literal!(d::BodyUnknowns { q });
struct_literal!(d::Shaft {
    name,
    start,
    axis,
    nodes,
    sections,
    disks,
    damping,
    spin
});
struct_literal!(d::ShaftNode { body, x });
struct_literal!(d::Section {
    length,
    diameter,
    inner_diameter,
    elements
});
struct_literal!(d::Disk {
    name,
    node,
    mass,
    ip,
    id
});
struct_literal!(d::Spin { rate, param });
struct_literal!(d::SpinParam {
    param,
    slope,
    offset
});
struct_literal!(d::Port { on, point });
struct_literal!(d::Bearing {
    name,
    law,
    rotor,
    stator,
    axis,
    air_gap,
    clearance,
    states,
    control,
    faults,
    hold,
    coils,
    roots
});
struct_literal!(d::Faults {
    power_loss,
    coil_time_constant,
    max_current,
    max_voltage,
    coil_inductance,
    coil_resistance,
    current_bandwidth,
    sensor_failure
});
struct_literal!(d::Touchdown {
    name,
    kind,
    rotor,
    stator,
    axis,
    clearance,
    radius,
    roots,
    outputs,
    race
});
struct_literal!(d::Root { name, item });
struct_literal!(d::Signal { name, law, data });
struct_literal!(d::Unbalance { name, body });
struct_literal!(d::Constraint {
    name,
    kind,
    mu,
    eta
});
struct_literal!(d::Output { name, unit });
struct_literal!(d::Unknown { name, of });
struct_literal!(d::Description {
    model,
    params,
    frames,
    bodies,
    shafts,
    bearings,
    unbalances,
    constraints,
    touchdowns,
    signals,
    outputs,
    roots,
    unknowns
});
struct_literal!(c::InstanceLayout {
    kernel,
    inputs,
    rows,
    output_cols,
    roots,
    jac,
    accel
});
struct_literal!(c::Check {
    rule,
    item,
    line,
    fields,
    slot,
    params
});
struct_literal!(c::Layout {
    description,
    differential,
    data,
    instances,
    pattern,
    initial,
    constraints,
    mu,
    states,
    unbalances,
    checks,
    data_owners,
    instance_owners
});

/// The contract's root module, as the `c::` of [`struct_literal`]'s paths.
mod c {
    pub(super) use super::{Check, InstanceLayout, Layout};
}

impl Static for Rule {
    fn tokens(&self) -> TokenStream {
        match *self {
            Rule::Positive => quote!(c::Rule::Positive),
            Rule::NonNegative => quote!(c::Rule::NonNegative),
            Rule::Normal => quote!(c::Rule::Normal),
            Rule::Between(low, high) => {
                let (low, high) = (low.tokens(), high.tokens());
                quote!(c::Rule::Between(#low, #high))
            }
            Rule::Fraction => quote!(c::Rule::Fraction),
            Rule::AtLeast(low) => {
                let low = low.tokens();
                quote!(c::Rule::AtLeast(#low))
            }
            Rule::Whole(low, high) => {
                let (low, high) = (low.tokens(), high.tokens());
                quote!(c::Rule::Whole(#low, #high))
            }
            Rule::Less => quote!(c::Rule::Less),
            Rule::AtMostTwice => quote!(c::Rule::AtMostTwice),
            Rule::NonNegativeComponents => quote!(c::Rule::NonNegativeComponents),
            Rule::PositiveDefinite => quote!(c::Rule::PositiveDefinite),
            Rule::Triangle => quote!(c::Rule::Triangle),
            Rule::LeadingCoefficient => quote!(c::Rule::LeadingCoefficient),
        }
    }
}

impl Static for BodyKind {
    fn tokens(&self) -> TokenStream {
        match self {
            BodyKind::Rigid => quote!(d::BodyKind::Rigid),
            BodyKind::ShaftNode { shaft, node } => {
                let (shaft, node) = (shaft.tokens(), node.tokens());
                quote!(d::BodyKind::ShaftNode { shaft: #shaft, node: #node })
            }
        }
    }
}

impl Static for Attachment {
    fn tokens(&self) -> TokenStream {
        match self {
            Attachment::Body(b) => {
                let b = b.tokens();
                quote!(d::Attachment::Body(#b))
            }
            Attachment::Frame(f) => {
                let f = f.tokens();
                quote!(d::Attachment::Frame(#f))
            }
        }
    }
}

impl Static for BearingLaw {
    fn tokens(&self) -> TokenStream {
        match self {
            BearingLaw::Linear => quote!(d::BearingLaw::Linear),
            BearingLaw::Nonlinear => quote!(d::BearingLaw::Nonlinear),
        }
    }
}

impl Static for SignalLaw {
    fn tokens(&self) -> TokenStream {
        match self {
            SignalLaw::Harmonic => quote!(d::SignalLaw::Harmonic),
            SignalLaw::Jonswap => quote!(d::SignalLaw::Jonswap),
            SignalLaw::Record { times, values } => {
                let (times, values) = (times.tokens(), values.tokens());
                quote!(d::SignalLaw::Record { times: #times, values: #values })
            }
        }
    }
}

impl Static for TouchdownKind {
    fn tokens(&self) -> TokenStream {
        match self {
            TouchdownKind::Radial => quote!(d::TouchdownKind::Radial),
            TouchdownKind::Annular => quote!(d::TouchdownKind::Annular),
            TouchdownKind::Axial => quote!(d::TouchdownKind::Axial),
        }
    }
}

impl Static for JointKind {
    fn tokens(&self) -> TokenStream {
        match self {
            JointKind::Fixed => quote!(d::JointKind::Fixed),
            JointKind::Revolute => quote!(d::JointKind::Revolute),
            JointKind::Prismatic => quote!(d::JointKind::Prismatic),
            JointKind::Spherical => quote!(d::JointKind::Spherical),
        }
    }
}

impl Static for ConstraintKind {
    fn tokens(&self) -> TokenStream {
        match self {
            ConstraintKind::UnitQuaternion(b) => {
                let b = b.tokens();
                quote!(d::ConstraintKind::UnitQuaternion(#b))
            }
            ConstraintKind::Joint(kind) => {
                let kind = kind.tokens();
                quote!(d::ConstraintKind::Joint(#kind))
            }
        }
    }
}

impl Static for BodyPart {
    fn tokens(&self) -> TokenStream {
        match self {
            BodyPart::Position => quote!(d::BodyPart::Position),
            BodyPart::Orientation => quote!(d::BodyPart::Orientation),
            BodyPart::Velocity => quote!(d::BodyPart::Velocity),
            BodyPart::Rate => quote!(d::BodyPart::Rate),
        }
    }
}

impl Static for Level {
    fn tokens(&self) -> TokenStream {
        match self {
            Level::Position => quote!(d::Level::Position),
            Level::Velocity => quote!(d::Level::Velocity),
        }
    }
}

impl Static for UnknownOf {
    fn tokens(&self) -> TokenStream {
        match self {
            UnknownOf::Body { body, part, k } => {
                let (body, part, k) = (body.tokens(), part.tokens(), k.tokens());
                quote!(d::UnknownOf::Body { body: #body, part: #part, k: #k })
            }
            UnknownOf::BearingState { bearing, stage, k } => {
                let (bearing, stage, k) = (bearing.tokens(), stage.tokens(), k.tokens());
                quote!(d::UnknownOf::BearingState { bearing: #bearing, stage: #stage, k: #k })
            }
            UnknownOf::BearingControl { bearing } => {
                let bearing = bearing.tokens();
                quote!(d::UnknownOf::BearingControl { bearing: #bearing })
            }
            UnknownOf::BearingHold { bearing } => {
                let bearing = bearing.tokens();
                quote!(d::UnknownOf::BearingHold { bearing: #bearing })
            }
            UnknownOf::BearingCoil { bearing, k } => {
                let (bearing, k) = (bearing.tokens(), k.tokens());
                quote!(d::UnknownOf::BearingCoil { bearing: #bearing, k: #k })
            }
            UnknownOf::RaceSpeed { touchdown } => {
                let touchdown = touchdown.tokens();
                quote!(d::UnknownOf::RaceSpeed { touchdown: #touchdown })
            }
            UnknownOf::Multiplier {
                constraint,
                level,
                k,
            } => {
                let (constraint, level, k) = (constraint.tokens(), level.tokens(), k.tokens());
                quote!(d::UnknownOf::Multiplier { constraint: #constraint, level: #level, k: #k })
            }
        }
    }
}

impl Static for Src {
    fn tokens(&self) -> TokenStream {
        match *self {
            Src::Y(i) => {
                let i = i.tokens();
                quote!(c::Src::Y(#i))
            }
            Src::Yp(i) => {
                let i = i.tokens();
                quote!(c::Src::Yp(#i))
            }
            Src::Data(i) => {
                let i = i.tokens();
                quote!(c::Src::Data(#i))
            }
            Src::Param(i) => {
                let i = i.tokens();
                quote!(c::Src::Param(#i))
            }
            Src::Time => quote!(c::Src::Time),
            Src::Frame(i) => {
                let i = i.tokens();
                quote!(c::Src::Frame(#i))
            }
            Src::Signal(i) => {
                let i = i.tokens();
                quote!(c::Src::Signal(#i))
            }
        }
    }
}

impl Static for CscPattern {
    fn tokens(&self) -> TokenStream {
        let (rows, cols) = (self.n_rows().tokens(), self.n_cols().tokens());
        let col_ptr = self.col_ptr().iter().map(Static::tokens);
        let row_idx = self.row_idx().iter().map(Static::tokens);
        quote!(c::CscPattern::from_static(#rows, #cols, &[#(#col_ptr),*], &[#(#row_idx),*]))
    }
}
