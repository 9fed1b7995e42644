//! Output: the streaming [`Sink`] trait (rows, events and, if asked for, accepted steps are
//! handed over as the run produces them),
//! [`CsvSink`] (flushes, so a run that fails keeps every row up to the failure), the
//! in-memory [`Solution`], [`NullSink`], and the [`Progress`] report for progress bars.

use std::io::{self, Write};

use crate::events::Event;

/// The column names a sink receives before the first row.
#[derive(Debug, Clone, Copy)]
pub struct Header<'a> {
    /// Names of the unknowns `y` (the same order as in the rows).
    pub unknown_names: &'a [String],
    /// Names of the outputs.
    pub output_names: &'a [String],
}

/// Receives the solution at each requested output time, as the run goes; and at each event
/// ([`Sink::event`]), and at every accepted step if it asks ([`Sink::observes_steps`]).
///
/// `row` is called from inside the integration loop: implementations that must not slow the
/// run down should avoid allocating there (a [`CsvSink`] over a file does not allocate). The
/// defaults of the other hooks do nothing, and a sink that does not observe steps costs the
/// run nothing per step.
pub trait Sink {
    /// Called once before the first row.
    fn begin(&mut self, header: Header<'_>) -> io::Result<()>;
    /// One output time: `t`, the unknowns `y`, their derivatives `yp` and the outputs.
    fn row(&mut self, t: f64, y: &[f64], yp: &[f64], outputs: &[f64]) -> io::Result<()>;
    /// Called once after the last row of a successful run and after a failure (so buffered
    /// sinks can flush what they have).
    fn finish(&mut self) -> io::Result<()> {
        Ok(())
    }
    /// Asked before every step: `true` stops the run where it is, with
    /// [`crate::IntegrateError::Stopped`] (the rows written so far kept, and the sink
    /// finished). The default never stops. This is how a program stops a run from outside
    /// (on Ctrl-C, a deadline): its sink reads a flag that the program sets; the runtime
    /// itself handles no signals.
    fn stop_requested(&mut self) -> bool {
        false
    }
    /// An event located by the run ([`crate::events`]): `y`, `yp` and the outputs at its time
    /// `event.t`, from the dense output of the step that found it (before the integration is
    /// restarted there). Called in time order among the rows (after the rows before
    /// `event.t`). The default does nothing.
    fn event(&mut self, event: &Event, y: &[f64], yp: &[f64], outputs: &[f64]) -> io::Result<()> {
        let _ = (event, y, yp, outputs);
        Ok(())
    }
    /// Whether [`Sink::accepted`] is to be called after every accepted step (asked once, at
    /// the start of a run; default false).
    fn observes_steps(&self) -> bool {
        false
    }
    /// With [`Sink::observes_steps`]: the solution at the end of an accepted step, or at the
    /// event where the run restarted within it, after that step's rows and events (a log can
    /// follow a contact's force between its onset and separation at the integrator's
    /// resolution, whatever the output interval). The default does nothing.
    fn accepted(&mut self, t: f64, y: &[f64], yp: &[f64], outputs: &[f64]) -> io::Result<()> {
        let _ = (t, y, yp, outputs);
        Ok(())
    }
}

/// A sink that drops everything (benches, tests of the step loop).
#[derive(Debug, Default, Clone, Copy)]
pub struct NullSink;

impl Sink for NullSink {
    fn begin(&mut self, _: Header<'_>) -> io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _: f64, _: &[f64], _: &[f64], _: &[f64]) -> io::Result<()> {
        Ok(())
    }
}

/// Writes rows as CSV: a header line `t,<outputs...>` (and the unknowns, if asked for), then
/// one line per output time, numbers in shortest round-trip exponent form (`1.5e-3`).
///
/// The writer is flushed after every `flush_every` rows (default 1), and on
/// [`Sink::finish`], so the file holds every row up to a failure even if the process is then
/// killed.
#[derive(Debug)]
pub struct CsvSink<W: Write> {
    out: W,
    include_unknowns: bool,
    flush_every: usize,
    rows_since_flush: usize,
    rows: usize,
}

impl<W: Write> CsvSink<W> {
    /// A CSV sink with columns `t` and the outputs.
    pub fn new(out: W) -> Self {
        Self {
            out,
            include_unknowns: false,
            flush_every: 1,
            rows_since_flush: 0,
            rows: 0,
        }
    }

    /// Also write the unknowns `y`, after the outputs.
    pub fn with_unknowns(mut self, yes: bool) -> Self {
        self.include_unknowns = yes;
        self
    }

    /// Flush after every `n` rows (`n >= 1`; 1 is the default).
    pub fn flush_every(mut self, n: usize) -> Self {
        self.flush_every = n.max(1);
        self
    }

    /// The number of data rows written.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write> Sink for CsvSink<W> {
    fn begin(&mut self, header: Header<'_>) -> io::Result<()> {
        write!(self.out, "t")?;
        for name in header.output_names {
            write!(self.out, ",{name}")?;
        }
        if self.include_unknowns {
            for name in header.unknown_names {
                write!(self.out, ",{name}")?;
            }
        }
        writeln!(self.out)?;
        self.out.flush()
    }

    fn row(&mut self, t: f64, y: &[f64], _yp: &[f64], outputs: &[f64]) -> io::Result<()> {
        write!(self.out, "{t:e}")?;
        for v in outputs {
            write!(self.out, ",{v:e}")?;
        }
        if self.include_unknowns {
            for v in y {
                write!(self.out, ",{v:e}")?;
            }
        }
        writeln!(self.out)?;
        self.rows += 1;
        self.rows_since_flush += 1;
        if self.rows_since_flush >= self.flush_every {
            self.rows_since_flush = 0;
            self.out.flush()?;
        }
        Ok(())
    }

    fn finish(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// The solution kept in memory: one entry per output time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Solution {
    /// Output times.
    pub t: Vec<f64>,
    /// `y` at each output time.
    pub y: Vec<Vec<f64>>,
    /// `y'` at each output time.
    pub yp: Vec<Vec<f64>>,
    /// Outputs at each output time.
    pub outputs: Vec<Vec<f64>>,
    /// Names of the unknowns.
    pub unknown_names: Vec<String>,
    /// Names of the outputs.
    pub output_names: Vec<String>,
}

impl Solution {
    /// An empty solution.
    pub fn new() -> Self {
        Self::default()
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The time series of unknown `i`.
    pub fn unknown(&self, i: usize) -> Vec<f64> {
        self.y.iter().map(|row| row[i]).collect()
    }

    /// The time series of output `i`.
    pub fn output(&self, i: usize) -> Vec<f64> {
        self.outputs.iter().map(|row| row[i]).collect()
    }
}

impl Sink for Solution {
    fn begin(&mut self, header: Header<'_>) -> io::Result<()> {
        self.unknown_names = header.unknown_names.to_vec();
        self.output_names = header.output_names.to_vec();
        Ok(())
    }

    fn row(&mut self, t: f64, y: &[f64], yp: &[f64], outputs: &[f64]) -> io::Result<()> {
        self.t.push(t);
        self.y.push(y.to_vec());
        self.yp.push(yp.to_vec());
        self.outputs.push(outputs.to_vec());
        Ok(())
    }
}

/// What a progress callback receives after every accepted step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// `(t − t₀) / (t_end − t₀)`, in `[0, 1]`.
    pub fraction: f64,
    /// Time reached.
    pub t: f64,
    /// The step size just used.
    pub h: f64,
    /// The BDF order just used.
    pub order: usize,
}
