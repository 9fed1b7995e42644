//! The `cse` stage: every kernel's residual, Jacobian and acceleration-level outputs, and the
//! data and frame programs, scheduled as instruction [`Tape`]s (each node an output needs,
//! once, children before parents: the common subexpressions of a kernel's outputs computed
//! once). The interpreter runs the tapes, the emitter prints them.

use mbd_contract::{KernelShape, ProgramShape};

use crate::dae::Dae;
use crate::dag::{ExprId, Tape};

/// One kernel's three tapes.
#[derive(Clone, Debug)]
pub struct KernelTapes {
    /// Its residual outputs, in the order of [`crate::dae::Kernel::residual`].
    pub residual: Tape,
    /// Its Jacobian outputs, in the order of [`crate::dae::Kernel::jacobian`].
    pub jacobian: Tape,
    /// Its acceleration-level outputs, in the order of [`crate::dae::Kernel::accel`].
    pub accel: Tape,
}

/// The tapes of a model.
#[derive(Clone, Debug)]
pub struct Schedule {
    /// Per kernel, in the order of [`Dae::kernels`].
    pub kernels: Vec<KernelTapes>,
    /// The data program's.
    pub data: Tape,
    /// Each frame's motion program's, in the order of [`Dae::frames`].
    pub frames: Vec<Tape>,
}

/// Schedules every tape of `dae`.
pub fn cse(dae: &Dae) -> Schedule {
    let kernels = dae.kernels.iter().map(|k| {
        let tape = |outputs: Vec<ExprId>| Tape::new(&k.dag, &outputs);
        KernelTapes {
            residual: tape(k.residual.iter().map(|r| r.1).collect()),
            jacobian: tape(k.jacobian.iter().map(|j| j.2).collect()),
            accel: tape(k.accel.iter().map(|a| a.1).collect()),
        }
    });
    Schedule {
        kernels: kernels.collect(),
        data: Tape::new(&dae.data.dag, &dae.data.outputs),
        frames: dae
            .frames
            .iter()
            .map(|f| Tape::new(&f.motion.dag, &f.motion.outputs))
            .collect(),
    }
}

impl Schedule {
    /// Each kernel's numbers of inputs and outputs, in the order of [`Dae::kernels`]: what the
    /// emitted code and the interpreter report as [`mbd_contract::Kernels::shape`].
    pub fn shapes(&self, dae: &Dae) -> Vec<KernelShape> {
        dae.kernels
            .iter()
            .zip(&self.kernels)
            .map(|(k, tapes)| KernelShape {
                inputs: k.inputs.len(),
                residual: tapes.residual.outputs.len(),
                jacobian: tapes.jacobian.outputs.len(),
                accel: tapes.accel.outputs.len(),
            })
            .collect()
    }

    /// The sizes of the data and frame programs and the signals these read ([`mbd_contract::Kernels::programs`]).
    pub fn programs(&self, dae: &Dae) -> ProgramShape {
        ProgramShape {
            params: dae.description.params.len(),
            data: self.data.outputs.len(),
            frames: self.frames.len(),
            signals: dae.description.signals.len(),
        }
    }
}
