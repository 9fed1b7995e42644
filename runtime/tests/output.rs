//! Output: interpolated rows at requested times (never by shortening steps), the CSV
//! format, progress reports, t_stop, and parameters.

mod common;

use mbd_runtime::{CsvSink, Integrator, Model, Options, ParamError, Progress, Solution};

#[test]
fn rows_come_at_requested_times_without_shortening_steps() {
    let opts = Options::with_tolerances(1e-8, 1e-10);
    // Few output times.
    let mut a = Integrator::new(common::oscillator(), 0.0, opts.clone()).unwrap();
    a.run(&[10.0], &mut Solution::new(), None).unwrap();
    // Many output times: the step sequence is the same, so is the step count.
    let mut b = Integrator::new(common::oscillator(), 0.0, opts).unwrap();
    let times = common::linspace(0.0, 10.0, 1000);
    let mut sol = Solution::new();
    b.run(&times, &mut sol, None).unwrap();
    // The first step size depends on the first output time (IDA's rule), so compare after
    // starting both at the same h: the counts agree within the start-up steps.
    let (sa, sb) = (a.stats().steps as i64, b.stats().steps as i64);
    assert!((sa - sb).abs() <= 12, "{sa} vs {sb} steps");
    assert_eq!(sol.len(), 1000);
    // Interpolated values are accurate between step points: error vs the closed form.
    let mut worst = 0.0f64;
    for (t, y) in sol.t.iter().zip(&sol.y) {
        let exact = common::oscillator_exact(*t);
        worst = worst.max((y[0] - exact[0]).abs());
    }
    assert!(worst < 1e-5, "interpolation error {worst:e}");
    // y' from the interpolant too: x' = v.
    for (y, yp) in sol.y.iter().zip(&sol.yp) {
        assert!((yp[0] - y[1]).abs() < 1e-5);
    }
}

#[test]
fn csv_has_a_header_and_round_trip_numbers() {
    let mut integrator = Integrator::new(common::oscillator(), 0.0, Options::default()).unwrap();
    let mut sink = CsvSink::new(Vec::new()).with_unknowns(true);
    integrator.run(&[0.0, 0.5, 1.0], &mut sink, None).unwrap();
    assert_eq!(sink.rows(), 3);
    let text = String::from_utf8(sink.into_inner()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,x_plus_v,x,v,s");
    assert_eq!(lines.len(), 4);
    // The row at t0 is the initial state exactly.
    let first: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(first, vec![0.0, 1.0, 1.0, 0.0, 1.0]);
    let last: Vec<f64> = lines[3].split(',').map(|v| v.parse().unwrap()).collect();
    let exact = common::oscillator_exact(1.0);
    assert!((last[2] - exact[0]).abs() < 1e-4);
}

#[test]
fn progress_reports_fraction_time_step_and_order() {
    let mut reports: Vec<Progress> = Vec::new();
    let mut integrator = Integrator::new(common::oscillator(), 0.0, Options::default()).unwrap();
    let mut cb = |p: Progress| reports.push(p);
    integrator
        .run(
            &common::linspace(0.0, 4.0, 4),
            &mut Solution::new(),
            Some(&mut cb),
        )
        .unwrap();
    assert_eq!(reports.len(), integrator.stats().steps);
    assert!(
        reports
            .windows(2)
            .all(|w| w[1].t > w[0].t && w[1].fraction >= w[0].fraction)
    );
    let last = reports.last().unwrap();
    assert_eq!(last.fraction, 1.0);
    assert!(
        reports
            .iter()
            .all(|p| p.h > 0.0 && (1..=5).contains(&p.order))
    );
    assert!(
        reports.iter().any(|p| p.order >= 3),
        "the order rises on a smooth problem"
    );
}

#[test]
fn t_stop_is_never_passed() {
    // The residual is only valid up to t = 1 (a model with a hard end time).
    let opts = Options {
        t_stop: Some(1.0),
        ..Options::default()
    };
    let mut integrator = Integrator::new(common::oscillator(), 0.0, opts).unwrap();
    let mut sol = Solution::new();
    integrator.run(&[0.3, 1.0], &mut sol, None).unwrap();
    assert!(
        integrator.t() <= 1.0 && integrator.t() > 1.0 - 1e-12,
        "t = {}",
        integrator.t()
    );
    assert_eq!(sol.len(), 2);
    // Without t_stop the last step overshoots 1 and the row at 1 is interpolated.
    let mut free = Integrator::new(common::oscillator(), 0.0, Options::default()).unwrap();
    free.run(&[0.3, 1.0], &mut Solution::new(), None).unwrap();
    assert!(free.t() > 1.0);
}

/// Regression: reaching `t_stop` leaves `t` a few ulps short of it (the last step is
/// `(t_stop − t)(1 − 4ε)`); that must count as having reached every output time up to
/// `t_stop`, not ask for another step "beyond t_stop".
#[test]
fn t_stop_reached_to_round_off_counts_as_reached() {
    // h_init > t_stop makes the very first step end at t_stop·(1 − 4ε), an ulp short of it.
    for ts in [1e-5, 3e-5, 7e-5, 1e-4] {
        let opts = Options {
            t_stop: Some(ts),
            h_init: Some(2.0 * ts),
            ..Options::default()
        };
        let mut integrator = Integrator::new(common::oscillator(), 0.0, opts).unwrap();
        let mut sol = Solution::new();
        integrator.run(&[ts / 3.0, ts], &mut sol, None).unwrap();
        assert_eq!(sol.t, vec![ts / 3.0, ts]);
        assert!(integrator.t() <= ts);
        let exact = common::oscillator_exact(ts);
        assert!((sol.y[1][0] - exact[0]).abs() < 1e-6, "t_stop {ts}");
        assert!(integrator.stats().steps <= 3, "{:?}", integrator.stats());
        // Asking for more beyond t_stop is refused, not run past it.
        let err = integrator
            .run(&[ts + 1.0], &mut Solution::new(), None)
            .unwrap_err();
        assert!(err.to_string().contains("beyond t_stop"), "{err}");
    }
}

#[test]
fn boxed_trait_objects_run_like_the_model_itself() {
    let times = common::linspace(0.0, 1.0, 5);
    let mut direct = Solution::new();
    Integrator::new(common::oscillator(), 0.0, Options::default())
        .unwrap()
        .run(&times, &mut direct, None)
        .unwrap();
    let boxed: Box<dyn Model> = Box::new(common::oscillator());
    let mut via_box = Solution::new();
    Integrator::new(boxed, 0.0, Options::default())
        .unwrap()
        .run(&times, &mut via_box, None)
        .unwrap();
    assert_eq!(direct, via_box);
}

#[test]
fn parameters_are_set_by_name_and_checked() {
    let mut model = common::oscillator();
    assert_eq!(model.param_names(), vec!["omega", "zeta"]);
    model.set_param("omega", 3.0).unwrap();
    assert!(matches!(
        model.set_param("omega", f64::INFINITY),
        Err(ParamError::NonFinite { .. })
    ));
    let err = model.set_param("mass", 1.0).unwrap_err();
    assert_eq!(
        err.to_string(),
        "unknown parameter `mass` (known: omega, zeta)"
    );
}

/// The integrator can be moved to a worker thread (parameter studies run in parallel).
#[test]
fn integrators_are_send() {
    fn assert_send<T: Send>(_: &T) {}
    let integrator =
        Integrator::new(common::chain::Chain::new(40), 0.0, Options::default()).unwrap();
    assert_send(&integrator);
    let handle = std::thread::spawn(move || {
        let mut integrator = integrator;
        integrator
            .run(&[0.1], &mut Solution::new(), None)
            .map(|_| integrator.stats().steps)
    });
    assert!(handle.join().unwrap().unwrap() > 0);
}

/// Regression: a model with no unknowns (only outputs of t) made the dense LU's triangular
/// solve underflow its index; it now runs, with rows at every output time.
#[test]
fn empty_models_run() {
    fn res(_: &[f64], _: f64, _: &[f64], _: &[f64], _: &mut [f64]) {}
    fn jac(_: &[f64], _: f64, _: &[f64], _: &[f64], _: f64, _: &mut dyn FnMut(usize, usize, f64)) {}
    for solver in [
        mbd_runtime::SolverChoice::Dense,
        mbd_runtime::SolverChoice::Sparse,
    ] {
        let model = common::Simple::new(&[], res, jac, vec![], vec![])
            .outputs(&["t2"], |_, t, _, _, out| out[0] = t * t);
        let options = Options {
            solver,
            ..Options::default()
        };
        let mut sol = Solution::new();
        let mut integrator = Integrator::new(model, 0.0, options).unwrap();
        integrator.run(&[0.5, 1.0], &mut sol, None).unwrap();
        assert_eq!(sol.outputs, vec![vec![0.25], vec![1.0]], "{solver:?}");
    }
}

/// A sink that asks the run to stop once it has `limit` rows, and counts `finish` calls.
struct StopAfter {
    rows: Solution,
    limit: usize,
    finished: usize,
}

impl mbd_runtime::Sink for StopAfter {
    fn begin(&mut self, header: mbd_runtime::Header<'_>) -> std::io::Result<()> {
        self.rows.begin(header)
    }
    fn row(&mut self, t: f64, y: &[f64], yp: &[f64], outputs: &[f64]) -> std::io::Result<()> {
        self.rows.row(t, y, yp, outputs)
    }
    fn finish(&mut self) -> std::io::Result<()> {
        self.finished += 1;
        Ok(())
    }
    fn stop_requested(&mut self) -> bool {
        self.rows.len() >= self.limit
    }
}

#[test]
fn a_sink_can_stop_the_run_between_steps() {
    let mut integrator = Integrator::new(common::oscillator(), 0.0, Options::default()).unwrap();
    let times = common::linspace(0.0, 10.0, 101);
    let mut sink = StopAfter {
        rows: Solution::new(),
        limit: 5,
        finished: 0,
    };
    let err = integrator.run(&times, &mut sink, None).unwrap_err();
    let mbd_runtime::IntegrateError::Stopped { t } = err else {
        panic!("{err}")
    };
    // Asked before each step: the run stops at the first step after the fifth row, with the
    // rows it wrote and the sink finished once.
    assert_eq!(sink.rows.len(), 5);
    assert_eq!(t, integrator.t());
    assert!(t >= times[4] && t < times[5], "t = {t}");
    assert_eq!(sink.finished, 1);
    assert!(
        err.to_string().contains("stopped on request at t = "),
        "{err}"
    );
}
