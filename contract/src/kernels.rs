//! How a model evaluates its element kernels: compiled functions in generated code, tapes in
//! the interpreter.

/// A model's kernels, called per instance through a [`crate::Layout`]'s tables.
pub trait Kernels {
    /// The per-instance data from the params.
    fn data(&self, params: &[f64], data: &mut [f64]);
    /// The motion of every frame at `t` (21 values each: q, q̇, q̈), from the params and the
    /// signals' values at `t` (3 per signal: value, rate, second rate; see
    /// [`crate::description::Signal`]).
    fn frames(&self, t: f64, params: &[f64], signals: &[f64], frames: &mut [f64]);
    /// Kernel `kernel`'s residual outputs.
    fn residual(&self, kernel: usize, inputs: &[f64], out: &mut [f64]);
    /// Kernel `kernel`'s Jacobian outputs.
    fn jacobian(&self, kernel: usize, inputs: &[f64], out: &mut [f64]);
    /// Kernel `kernel`'s acceleration-level constraint outputs.
    fn accel(&self, kernel: usize, inputs: &[f64], out: &mut [f64]);
    /// Kernel `kernel`'s numbers of inputs and outputs, `None` if there is no such kernel: what
    /// a layout's instances must agree with.
    fn shape(&self, kernel: usize) -> Option<KernelShape>;
    /// The numbers of params, data slots, frames and signals that [`Kernels::data`] and
    /// [`Kernels::frames`] read and write: what a layout must agree with.
    fn programs(&self) -> ProgramShape;
}

/// The sizes of a model's data and frame programs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProgramShape {
    /// Params the programs read.
    pub params: usize,
    /// Data slots the data program writes.
    pub data: usize,
    /// Frames (21 values each) the frame programs write.
    pub frames: usize,
    /// Signals (3 values each) the frame programs read.
    pub signals: usize,
}

/// A kernel's numbers of inputs and of each kind of output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KernelShape {
    /// Inputs.
    pub inputs: usize,
    /// Residual outputs (an output kernel's are its output columns).
    pub residual: usize,
    /// Jacobian outputs.
    pub jacobian: usize,
    /// Acceleration-level outputs.
    pub accel: usize,
}

impl KernelShape {
    /// The most outputs of any kind.
    pub fn outputs(&self) -> usize {
        self.residual.max(self.jacobian).max(self.accel)
    }
}
