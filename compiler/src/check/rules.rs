//! Which admissibility rule ([`mbd_contract::Rule`]) each item's fields obey, one row per rule,
//! and how the checker applies them.
//!
//! The checker applies a row to the values it knows (params at their defaults). A row whose
//! values depend on params is also kept in the [`CheckedModel`](crate::model::CheckedModel) as a
//! [`RuledValue`]; lowering puts those values into the data program and the layout's checks, so
//! that the runtime refuses a param value by the same rule, in the same words.

use mbd_contract::Rule;
use mbd_contract::description::{MAX_HARMONICS, MAX_SEED};
use mbd_dsl::ast::Field;
use mbd_dsl::{Code, Diagnostic, Span};

use super::Checker;
use super::fields::FieldSpec;
use super::items::field_span;
use super::value::{Num, Val, Variability};
use crate::diagnostics::codes;
use crate::model::RuledValue;

/// One rule over one or a few fields of an item (a row applies only when all its fields are
/// given).
#[derive(Clone, Copy)]
pub(super) struct FieldRule {
    /// The fields, in the order the rule reads them.
    pub fields: &'static [&'static str],
    /// The rule.
    pub rule: Rule,
    /// The diagnostic's code.
    pub code: Code,
    /// Why the rule holds, for the diagnostic's hint ("" for none).
    pub hint: &'static str,
    /// The values of its fields that have defaults, for when they are not given: the rule
    /// then reads the default (a row without them applies only when all its fields are
    /// given).
    pub defaults: &'static [(&'static str, f64)],
}

const fn rule(
    fields: &'static [&'static str],
    rule: Rule,
    code: Code,
    hint: &'static str,
) -> FieldRule {
    FieldRule {
        fields,
        rule,
        code,
        hint,
        defaults: &[],
    }
}

use Rule::{
    AtLeast, AtMostTwice, Between, Fraction, Less, NonNegative, NonNegativeComponents, Positive,
    PositiveDefinite, Triangle, Whole,
};

pub(super) const MATERIAL: &[FieldRule] = &[
    rule(&["E"], Positive, codes::MATERIAL, ""),
    rule(&["rho"], Positive, codes::MATERIAL, ""),
    rule(&["G"], Positive, codes::MATERIAL, ""),
    rule(&["nu"], Between(-1.0, 0.5), codes::MATERIAL, ""),
];
pub(super) const BODY: &[FieldRule] = &[
    rule(&["mass"], Positive, codes::NON_POSITIVE_MASS, ""),
    rule(
        &["inertia"],
        PositiveDefinite,
        codes::INERTIA_NOT_SPD,
        "the inertia tensor of a real body is symmetric, with every principal moment positive",
    ),
    rule(
        &["inertia"],
        Triangle,
        codes::INERTIA_TRIANGLE,
        "for every real body I1 + I2 >= I3; check the units and the axes",
    ),
];
/// A circular section's diameters (a beam's or a shaft section's).
const CIRCLE: [FieldRule; 3] = [
    rule(&["diameter"], Positive, codes::SECTION, ""),
    rule(&["inner_diameter"], NonNegative, codes::SECTION, ""),
    rule(
        &["inner_diameter", "diameter"],
        Less,
        codes::SECTION,
        "a hollow section's bore is smaller than its outside",
    ),
];
pub(super) const BEAM: &[FieldRule] = &[
    CIRCLE[0],
    CIRCLE[1],
    CIRCLE[2],
    rule(&["area"], Positive, codes::SECTION, ""),
    rule(&["Iy"], Positive, codes::SECTION, ""),
    rule(&["Iz"], Positive, codes::SECTION, ""),
    rule(&["J"], Positive, codes::SECTION, ""),
    rule(&["shear_factor"], Positive, codes::SECTION, ""),
    rule(&["damping"], NonNegative, codes::NEGATIVE, ""),
];
pub(super) const SHAFT: &[FieldRule] = &[
    rule(&["damping"], NonNegative, codes::NEGATIVE, ""),
    rule(&["shear_factor"], Positive, codes::SECTION, ""),
];
pub(super) const SECTION: &[FieldRule] = &CIRCLE;
pub(super) const DISK: &[FieldRule] = &[
    rule(&["mass"], Positive, codes::NON_POSITIVE_MASS, ""),
    rule(&["ip"], NonNegative, codes::INERTIA_NOT_SPD, ""),
    rule(&["id"], NonNegative, codes::INERTIA_NOT_SPD, ""),
    rule(
        &["ip", "id"],
        AtMostTwice,
        codes::INERTIA_TRIANGLE,
        "the triangle inequality: the polar moment of a disk is at most twice its diametral moment",
    ),
];
pub(super) const BEARING: &[FieldRule] = &[
    rule(&["ki"], Positive, codes::BEARING_GAIN, ""),
    rule(&["pole_area"], Positive, codes::BEARING_GAIN, ""),
    rule(&["turns"], Positive, codes::BEARING_GAIN, ""),
    rule(&["mu0_a_n2"], Positive, codes::BEARING_GAIN, ""),
    rule(&["bias_current"], Positive, codes::BEARING_GAIN, ""),
    rule(&["kx"], NonNegative, codes::BEARING_GAIN, ""),
    rule(&["air_gap"], Positive, codes::AIR_GAP, ""),
    rule(&["clearance"], Positive, codes::CLEARANCE, ""),
    rule(
        &["clearance", "air_gap"],
        Less,
        codes::CLEARANCE,
        "the touchdown bearing's clearance is smaller than the magnetic air gap, or the rotor would hit the magnet first",
    ),
    rule(&["coil_time_constant"], NonNegative, codes::NEGATIVE, ""),
    rule(&["max_current"], Positive, codes::BEARING_GAIN, ""),
    rule(&["max_voltage"], Positive, codes::BEARING_GAIN, ""),
    rule(&["coil_inductance"], Positive, codes::BEARING_GAIN, ""),
    rule(&["coil_resistance"], NonNegative, codes::NEGATIVE, ""),
    rule(&["current_bandwidth"], Positive, codes::BEARING_GAIN, ""),
    rule(
        &["bias_current", "max_current"],
        Less,
        codes::BEARING_GAIN,
        "the amplifier must carry the bias current, or both coils are at their limit at the centre and the loop has no authority there",
    ),
];
const PASSIVE: &str = "a passive mount has no negative stiffness or damping";
pub(super) const MOUNT: &[FieldRule] = &[
    rule(
        &["stiffness"],
        NonNegativeComponents,
        codes::NEGATIVE,
        PASSIVE,
    ),
    rule(
        &["damping"],
        NonNegativeComponents,
        codes::NEGATIVE,
        PASSIVE,
    ),
    rule(
        &["rot_stiffness"],
        NonNegativeComponents,
        codes::NEGATIVE,
        PASSIVE,
    ),
    rule(
        &["rot_damping"],
        NonNegativeComponents,
        codes::NEGATIVE,
        PASSIVE,
    ),
];
pub(super) const TOUCHDOWN: &[FieldRule] = &[
    rule(&["clearance"], Positive, codes::CONTACT, ""),
    rule(&["stiffness"], Positive, codes::CONTACT, ""),
    rule(
        &["exponent"],
        AtLeast(1.0),
        codes::CONTACT,
        "below 1 the law's stiffness k n delta^(n-1) is infinite at first contact",
    ),
    rule(
        &["restitution"],
        Fraction,
        codes::CONTACT,
        "e = 1 is an elastic impact; above 1 an impact would gain energy, and a dead stop (e = 0) has no finite Hunt-Crossley damping",
    ),
    rule(&["impact_speed"], Positive, codes::CONTACT, ""),
    rule(&["friction"], NonNegative, codes::NEGATIVE, ""),
    rule(&["slip_speed"], Positive, codes::CONTACT, ""),
    rule(&["radius"], Positive, codes::CONTACT, ""),
    rule(&["race_inertia"], Positive, codes::CONTACT, ""),
    rule(&["race_drag"], NonNegative, codes::NEGATIVE, ""),
];
pub(super) const SIGNAL: &[FieldRule] = &[
    rule(&["frequency"], NonNegative, codes::SIGNAL, ""),
    rule(&["significant_amplitude"], NonNegative, codes::SIGNAL, ""),
    rule(&["peak_period"], Positive, codes::SIGNAL, ""),
    rule(
        &["gamma"],
        AtLeast(1.0),
        codes::SIGNAL,
        "gamma scales the spectrum's peak: 1 leaves the Pierson-Moskowitz spectrum, 3.3 is the mean JONSWAP sea",
    ),
    rule(&["seed"], Whole(0.0, MAX_SEED), codes::SIGNAL, ""),
    rule(
        &["components"],
        Whole(1.0, MAX_HARMONICS),
        codes::SIGNAL,
        "each harmonic is evaluated at every step; a few hundred resolve a sea state's spectrum",
    ),
    rule(&["band_low"], Positive, codes::SIGNAL, ""),
    FieldRule {
        defaults: &[("band_low", 0.5), ("band_high", 3.0)],
        ..rule(&["band_low", "band_high"], Less, codes::SIGNAL, "")
    },
];
pub(super) const UNBALANCE: &[FieldRule] = &[rule(&["amount"], NonNegative, codes::NEGATIVE, "")];

/// An item's (or a shaft entry's) block, as its rules see it.
pub(super) struct RuledBlock<'b, 'f> {
    /// The kind's word in messages ("body", "section").
    pub what: &'static str,
    /// The kind's fields.
    pub specs: &'static [FieldSpec],
    /// The block's fields.
    pub fields: &'b [&'f Field],
    /// Where the item is (for a missing required field).
    pub at: Span,
    /// The item as run-time messages name it: "body `rotor`", "section 2 of shaft `s`".
    pub item: String,
}

impl Checker<'_> {
    /// Applies `rules` to `block`: each field evaluated once, each rule whose fields are all
    /// given and known checked at the params' defaults (a breach is an error at the first
    /// field), and each whose values depend on params kept for run time.
    pub(super) fn apply_rules(&mut self, block: &RuledBlock<'_, '_>, rules: &[FieldRule]) {
        let mut values: Vec<(&str, Option<Val>)> = Vec::new();
        for r in rules {
            for &name in r.fields {
                if !values.iter().any(|(n, _)| *n == name) {
                    let v = self.field(block.what, block.specs, block.fields, name, block.at);
                    values.push((name, v));
                }
            }
        }
        let given = |name: &str| field_span(block.fields, name).is_some();
        for r in rules {
            // A field not given reads its default where the row has one.
            let default = |name: &str| {
                let d = r.defaults.iter().find(|(n, _)| *n == name)?;
                (!given(name)).then_some(d.1)
            };
            if r.fields.iter().all(|n| default(n).is_some()) {
                continue; // only defaults: the language's own, admissible
            }
            let defaults: Vec<(&str, Val)> = r
                .fields
                .iter()
                .filter_map(|&n| Some((n, Val::scalar(default(n)?, Variability::Constant))))
                .collect();
            let vals: Option<Vec<&Val>> = r
                .fields
                .iter()
                .map(|name| match defaults.iter().find(|(n, _)| n == name) {
                    Some((_, v)) => Some(v),
                    None => values.iter().find(|(n, _)| n == name)?.1.as_ref(),
                })
                .collect();
            let Some(vals) = vals else { continue };
            let numbers: Option<Vec<Vec<f64>>> = vals.iter().map(|v| flat(v)).collect();
            let Some(numbers) = numbers.map(|n| n.concat()) else {
                continue;
            };
            if numbers.len() != r.rule.arity() {
                continue;
            }
            let by_param = vals.iter().any(|v| v.var == Variability::Param);
            if let Some(why) = r.rule.breach(r.fields, &numbers) {
                let span = field_span(block.fields, r.fields[0]).unwrap_or(block.at);
                let label = match r.rule.arity() {
                    1 => format!("{}", numbers[0]),
                    _ => "not admissible".to_string(),
                };
                let mut d = Diagnostic::error(r.code, why, span, label);
                if by_param {
                    d = d.with_hint("this is its value with every param at its default");
                } else if !r.hint.is_empty() {
                    d = d.with_hint(r.hint);
                }
                self.diagnostics.push(d);
            } else if by_param {
                let exprs = r.fields.iter().filter_map(|name| match default(name) {
                    Some(d) => Some(mbd_dsl::ast::Expr {
                        kind: mbd_dsl::ast::ExprKind::Number(d),
                        span: block.at,
                    }),
                    None => {
                        let f = block.fields.iter().find(|f| f.name.text == *name)?;
                        Some(f.value.clone())
                    }
                });
                self.ruled.push(RuledValue {
                    rule: r.rule,
                    item: block.item.clone(),
                    span: block.at,
                    fields: r.fields.iter().map(|f| f.to_string()).collect(),
                    exprs: exprs.collect(),
                });
            }
        }
    }
}

/// A scalar's, vector's or matrix's numbers (row by row), when known.
fn flat(v: &Val) -> Option<Vec<f64>> {
    match v.num.as_ref()? {
        Num::Scalar(x) => Some(vec![*x]),
        Num::Vec3(x) => Some(x.to_vec()),
        Num::Mat3(m) => Some(m.iter().flatten().copied().collect()),
        _ => None,
    }
}
