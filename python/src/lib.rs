//! `mbd._mbd`: the Rust side of the Python package `mbd` (`python/mbd/__init__.py` wraps it).
//!
//! - [`check`]: a model's diagnostics as `Diagnostic` objects; a model with errors raises
//!   `ModelError` carrying them.
//! - [`Model`]: a compiled model by name or a `.mbd` file (checked once), its params, outputs
//!   and description, and `simulate`, which integrates it exactly as `mbd simulate` does (the
//!   same plan, the same output times: the same numbers to the last digit) with the GIL
//!   released, and Ctrl-C (a Python `KeyboardInterrupt`) stopping it between two steps.
//!
//! A Python `Model` holds only what builds a model (a [`Recipe`] and the params set), which
//! is `Send`; each `simulate` builds its model inside the released-GIL section, so the
//! runtime's models, which are not `Send`, never cross threads.

use std::sync::atomic::{AtomicBool, Ordering};

use mbd_cli::models::Recipe;
use mbd_cli::simulate::{RunSettings, output_times, prepare, start};
use mbd_runtime::{IntegrateError, Model as _, Sink};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

create_exception!(_mbd, MbdError, PyException, "An error of mbd.");
create_exception!(
    _mbd,
    ModelError,
    MbdError,
    "A model with errors: `.diagnostics` lists them."
);
create_exception!(
    _mbd,
    SimulationError,
    MbdError,
    "A run that stopped: `.result` keeps the rows computed before it."
);

/// One diagnostic of a model: its code, message, where (line and column, from 1), whether it
/// is an error, and its rendering as `mbd check` prints it.
#[pyclass(frozen, get_all, skip_from_py_object)]
#[derive(Clone)]
struct Diagnostic {
    code: String,
    title: String,
    message: String,
    error: bool,
    line: usize,
    column: usize,
    rendered: String,
}

#[pymethods]
impl Diagnostic {
    fn __repr__(&self) -> String {
        format!(
            "Diagnostic({} at {}:{}: {})",
            self.code, self.line, self.column, self.message
        )
    }
}

/// The diagnostics of `source` (its name for messages, its text).
fn diagnostics(name: &str, text: &str, all: &[mbd_dsl::Diagnostic]) -> Vec<Diagnostic> {
    all.iter()
        .map(|d| {
            let (line, column) = mbd_dsl::line_col(text, d.span().start);
            Diagnostic {
                code: d.code.id.to_string(),
                title: d.code.title.to_string(),
                message: d.message.clone(),
                error: d.is_error(),
                line,
                column,
                rendered: mbd_compiler::render(
                    name,
                    text,
                    std::slice::from_ref(d),
                    mbd_compiler::Style::Plain,
                ),
            }
        })
        .collect()
}

/// A model's text: `path_or_text` read if it names a file, else taken as the text itself.
fn source(path_or_text: &str) -> PyResult<mbd_compiler::Source> {
    let path = std::path::Path::new(path_or_text);
    let one_line = !path_or_text.contains('\n');
    if one_line && path.is_file() {
        return mbd_compiler::Source::read(path)
            .map_err(|e| MbdError::new_err(format!("{path_or_text}: {e}")));
    }
    // A single line naming a `.mbd` file is a path that is not there, not a model's text.
    if one_line && path_or_text.trim_end().ends_with(".mbd") {
        return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
            "{path_or_text}: no such file"
        )));
    }
    Ok(mbd_compiler::Source::new("<text>", path_or_text))
}

/// Raises `ModelError` for a model with errors, with its diagnostics.
fn model_error(py: Python<'_>, failed: &mbd_compiler::Failed) -> PyErr {
    let rendered = failed.render(mbd_compiler::Style::Plain);
    let list = diagnostics(
        &failed.source.name,
        &failed.source.text,
        &failed.diagnostics,
    );
    let error = ModelError::new_err(rendered);
    let value = error.value(py);
    let _ = value.setattr("diagnostics", list);
    error
}

/// The diagnostics of a model (a path or its text): warnings if it checks; raises
/// `ModelError` (with `.diagnostics`) if it has errors.
#[pyfunction]
fn check(py: Python<'_>, path_or_text: &str) -> PyResult<Vec<Diagnostic>> {
    let source = source(path_or_text)?;
    match mbd_compiler::check_source(&source) {
        Ok(model) => Ok(diagnostics(&source.name, &source.text, &model.warnings)),
        Err(failed) => Err(model_error(py, &failed)),
    }
}

/// A model: compiled into mbd (`Model.compiled(name)`) or a `.mbd` file
/// (`Model.load(path)`, checked once, run by the interpreter).
#[pyclass(module = "mbd._mbd")]
struct Model {
    name: String,
    recipe: Recipe,
    /// The params set so far, in the order set (applied as one change before each run).
    set: Vec<(String, f64)>,
}

/// A model built from its recipe, for reading what it is.
fn built(recipe: &Recipe) -> PyResult<Box<dyn mbd_runtime::Model>> {
    recipe.build().map_err(|e| MbdError::new_err(e.to_string()))
}

/// A run's rows, kept in memory; it asks the run to stop when `stop` is set (Ctrl-C in
/// Python, seen by the thread that holds the GIL).
struct Rows {
    t: Vec<f64>,
    outputs: Vec<f64>,
    columns: usize,
    stop: &'static AtomicBool,
}

impl Sink for Rows {
    fn begin(&mut self, header: mbd_runtime::Header<'_>) -> std::io::Result<()> {
        self.columns = header.output_names.len();
        Ok(())
    }
    fn row(&mut self, t: f64, _y: &[f64], _yp: &[f64], outputs: &[f64]) -> std::io::Result<()> {
        self.t.push(t);
        self.outputs.extend_from_slice(outputs);
        Ok(())
    }
    fn stop_requested(&mut self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

#[pymethods]
impl Model {
    /// The model compiled into mbd under `name` (`mbd.compiled_models()` lists them).
    #[staticmethod]
    fn compiled(name: &str) -> PyResult<Model> {
        match mbd_cli::models::compiled(name) {
            Some(m) => {
                m.map_err(|e| MbdError::new_err(e.to_string()))?;
                Ok(Model {
                    name: name.to_string(),
                    recipe: Recipe::Compiled(name.to_string()),
                    set: Vec::new(),
                })
            }
            None => Err(PyValueError::new_err(format!(
                "no compiled model is named `{name}`; they are: {}",
                mbd_models::COMPILED.join(", ")
            ))),
        }
    }

    /// The model of a `.mbd` file, checked (raises `ModelError` if it has errors).
    #[staticmethod]
    fn load(py: Python<'_>, path: &str) -> PyResult<Model> {
        let source = mbd_compiler::Source::read(std::path::Path::new(path))
            .map_err(|e| MbdError::new_err(format!("{path}: {e}")))?;
        let checked = mbd_compiler::check_source(&source).map_err(|f| model_error(py, &f))?;
        let name = std::path::Path::new(path)
            .file_stem()
            .map_or_else(|| "model".into(), |s| s.to_string_lossy().into_owned());
        Ok(Model {
            name,
            recipe: Recipe::Checked {
                source: source.name,
                model: Box::new(checked),
            },
            set: Vec::new(),
        })
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// The params: name → (value now, default, unit, doc).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let model = built(&self.recipe)?;
        let dict = PyDict::new(py);
        let description = model.description();
        for name in model.param_names() {
            let p = description.and_then(|d| d.params.iter().find(|p| *p.name == *name));
            let default = p.map_or(f64::NAN, |p| p.default);
            let value = self
                .set
                .iter()
                .rev()
                .find(|(n, _)| *n == name)
                .map_or(default, |(_, v)| *v);
            let (unit, doc) = p.map_or((String::new(), String::new()), |p| {
                (p.unit.to_string(), p.doc.to_string())
            });
            dict.set_item(&name, (value, default, unit, doc))?;
        }
        Ok(dict)
    }

    /// The output columns' names, in order.
    #[getter]
    fn outputs(&self) -> PyResult<Vec<String>> {
        Ok(built(&self.recipe)?.output_names())
    }

    /// Sets params (`model.set(m=60)`), checked by the model's rules as one change; raises
    /// `ValueError` naming the rule a value breaks, and changes nothing then.
    #[pyo3(signature = (**values))]
    fn set(&mut self, values: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let mut set = self.set.clone();
        for (k, v) in values.into_iter().flatten() {
            set.push((k.extract()?, v.extract()?));
        }
        let mut model = built(&self.recipe)?;
        mbd_cli::simulate::set_params(&mut *model, &set)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        self.set = set;
        Ok(())
    }

    /// Integrates the model from t = 0 to `t_end` as `mbd simulate` does, rows every
    /// `dt_out` (default `t_end`/1000) and at `t_end`. Returns a dict: `t` (1-D array),
    /// `outputs` (2-D, a column per output), `names`, and `stats`. A run that stops raises
    /// `SimulationError` whose `.result` is that dict up to where it got; Ctrl-C raises
    /// `KeyboardInterrupt` the same way. The GIL is released while it integrates.
    #[pyo3(signature = (t_end, dt_out=None, rtol=1e-6, atol=1e-8, max_steps=None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        t_end: f64,
        dt_out: Option<f64>,
        rtol: f64,
        atol: f64,
        max_steps: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let times = output_times(t_end, dt_out).map_err(PyValueError::new_err)?;
        let settings = RunSettings {
            rtol,
            max_steps: max_steps.unwrap_or(mbd_runtime::Options::default().max_steps),
            choices: mbd_cli::integration::Choices {
                atol,
                ..Default::default()
            },
        };
        let (recipe, set, name) = (&self.recipe, &self.set, self.name.as_str());
        static STOP: AtomicBool = AtomicBool::new(false);
        STOP.store(false, Ordering::Relaxed);
        // Python's signal handlers run on the main thread with the GIL: a watcher there
        // would need the GIL, so the run's sink reads a flag this thread sets when Python
        // reports a pending signal, checked every 50 ms while the run goes on.
        let outcome = std::thread::scope(|scope| {
            let run = scope.spawn(
                move || -> Result<(Rows, Result<(), IntegrateError>, String), String> {
                    let mut model = recipe.build().map_err(|e| e.to_string())?;
                    mbd_cli::simulate::set_params(&mut *model, set).map_err(|e| e.to_string())?;
                    let prepared =
                        prepare(model, name, t_end, &settings).map_err(|e| e.to_string())?;
                    let mut integrator =
                        start(prepared.model, prepared.options, &prepared.plan, name)
                            .map_err(|e| e.to_string())?;
                    let mut rows = Rows {
                        t: Vec::new(),
                        outputs: Vec::new(),
                        columns: 0,
                        stop: &STOP,
                    };
                    let result = integrator.run(&times, &mut rows, None);
                    let stats = format!("{:?}", integrator.stats());
                    Ok((rows, result, stats))
                },
            );
            while !run.is_finished() {
                py.detach(|| std::thread::sleep(std::time::Duration::from_millis(20)));
                if py.check_signals().is_err() {
                    STOP.store(true, Ordering::Relaxed);
                }
            }
            run.join()
        });
        let (rows, result, stats) = match outcome {
            Ok(Ok(done)) => done,
            Ok(Err(message)) => return Err(MbdError::new_err(message)),
            Err(_) => return Err(MbdError::new_err("the run panicked (a bug of mbd)")),
        };
        let dict = PyDict::new(py);
        let n = rows.t.len();
        let columns = rows.columns;
        dict.set_item("t", PyArray1::from_vec(py, rows.t))?;
        let outputs = PyArray1::from_vec(py, rows.outputs).reshape([n, columns])?;
        dict.set_item("outputs", outputs)?;
        dict.set_item(
            "names",
            PyList::new(py, built(&self.recipe)?.output_names())?,
        )?;
        dict.set_item("stats", stats)?;
        match result {
            Ok(()) => Ok(dict),
            Err(IntegrateError::Stopped { t }) => {
                let error = pyo3::exceptions::PyKeyboardInterrupt::new_err(format!(
                    "{}: stopped by Ctrl-C at t = {t}; `.result` keeps the rows before it",
                    self.name
                ));
                let _ = error.value(py).setattr("result", dict);
                Err(error)
            }
            Err(e) => {
                let error = SimulationError::new_err(format!("{}: {e}", self.name));
                let _ = error.value(py).setattr("result", dict);
                Err(error)
            }
        }
    }

    fn __repr__(&self) -> String {
        format!("Model({:?})", self.name)
    }
}

/// The names of the models compiled into mbd.
#[pyfunction]
fn compiled_models() -> Vec<&'static str> {
    mbd_models::COMPILED.to_vec()
}

#[pymodule]
fn _mbd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(compiled_models, m)?)?;
    m.add_class::<Model>()?;
    m.add_class::<Diagnostic>()?;
    m.add("MbdError", m.py().get_type::<MbdError>())?;
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
