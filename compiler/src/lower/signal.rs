//! Signals (`signal NAME = KIND { .. }`): their fields into the data program, in the order
//! [`SignalLaw`] lists them (absent ones at their defaults), and their part of the
//! description. The runtime realises each from these data (`mbd_runtime::signals`); frames
//! and loads read its value and rates as inputs (`Input::Signal`).

use mbd_contract::description::{self as d, SignalLaw};
use mbd_dsl::ast::Item;

use super::expr::SymVal;
use super::{Builder, LowerError};
use crate::model::SignalKind;

/// Each law's fields in data-slot order, with their defaults (`None`: required).
const HARMONIC: &[(&str, Option<f64>)] = &[
    ("amplitude", None),
    ("frequency", None),
    ("phase", Some(0.0)),
];
const JONSWAP: &[(&str, Option<f64>)] = &[
    ("significant_amplitude", None),
    ("peak_period", None),
    ("gamma", Some(3.3)),
    ("seed", Some(1.0)),
    ("components", Some(200.0)),
    ("band_low", Some(0.5)),
    ("band_high", Some(3.0)),
];
const RECORD: &[(&str, Option<f64>)] = &[("offset", Some(0.0))];

impl Builder<'_> {
    /// Signal `index` (source order): its data slots and its description.
    pub(super) fn signal(&mut self, index: usize, item: &Item) -> Result<(), LowerError> {
        let checked = self
            .model
            .signals
            .get(index)
            .ok_or_else(|| LowerError::Internal("a signal the checker did not pass".into()))?;
        let (law, fields) = match &checked.kind {
            SignalKind::Harmonic => (SignalLaw::Harmonic, HARMONIC),
            SignalKind::Jonswap => (SignalLaw::Jonswap, JONSWAP),
            SignalKind::Record { times, values, .. } => (
                SignalLaw::Record {
                    times: times.clone().into(),
                    values: values.clone().into(),
                },
                RECORD,
            ),
        };
        let mut values = Vec::with_capacity(fields.len());
        for &(name, default) in fields {
            let value = match (self.data_field(item, name)?, default) {
                (Some(SymVal::Scalar(x)), _) => x,
                (None, Some(default)) => self.data.dag.constant(default),
                _ => return Err(LowerError::Internal(format!("a signal's `{name}`"))),
            };
            values.push(value);
        }
        let data = self.data_slots(&values);
        self.notes.signals.push(d::Signal {
            name: checked.name.clone().into(),
            law,
            data,
        });
        Ok(())
    }
}
