//! The commands of `mbd` as a library, so that tests and benches call them directly: model
//! simulation (`simulate`), plots (`plot`), bearing coefficients (`coefficients`) and the
//! paper's studies (`studies`); `memory` gives the summaries' peak memory.

pub mod coefficients;
pub mod memory;
pub mod plot;
pub mod simulate;
pub mod studies;
