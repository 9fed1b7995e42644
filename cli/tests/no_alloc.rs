//! The pump study's step loop does not allocate once its integrator is built: the compiled
//! pump on a pitching deck with `mbd pump`'s unknowns (the rotor co-rotating, every body
//! relative to the deck: `CoRotating` with a `Carrier`), Radau IIA with its renewals by cost
//! and the refactoring sparse LU, stepped and interpolated under a counting global allocator.

#![allow(
    unsafe_code,
    reason = "a GlobalAlloc implementation is unsafe by definition"
)]

// The runtime's counting allocator, shared by path: it installs the global allocator of the
// binary that includes it, so it is no library item.
#[path = "../../runtime/tests/common/counting.rs"]
mod counting;

use mbd_cli::simulate::co_rotating;
use mbd_cli::studies::pump::{PUMP_COSTS, SLOWEST_MODE};
use mbd_runtime::{Integrator, Method, Model, Options, SparseLuKind, Tolerance};

#[test]
fn the_pump_study_step_loop_does_not_allocate() {
    let (v, allocations) = counting::count(|| vec![1u8; 10]);
    assert_eq!((v.len(), allocations), (10, 1), "the counter counts");
    let mut pump = mbd_cli::simulate::compiled("maglev_pump")
        .expect("a compiled model")
        .expect("the compiled pump");
    // The deck pitches from t = 0.05 s as the rotor lifts off, ramped up over 1 s (a quicker
    // one drives the rotor past its touchdown clearance): the counted steps see its motion,
    // and with it the carrier's transforms.
    let deck = [
        ("pitch", std::f64::consts::FRAC_PI_6),
        ("deck_start", 0.05),
        ("deck_ramp", 1.0),
    ];
    for (name, value) in deck {
        pump.set_param(name, value).expect("a param of the pump");
    }
    let model = co_rotating(pump, Some("deck")).expect("the pump's spins and deck");
    let options = Options {
        method: Method::Radau5,
        radau_jacobian_reuse: 0.1,
        radau_keep_step: [0.9, 2.0],
        radau_costs: Some(PUMP_COSTS),
        atol: Tolerance::with_rates(&*model, 1e-8, 1e-8 * SLOWEST_MODE),
        ..Options::with_tolerances(1e-6, 1e-8)
    };
    let mut integrator = Integrator::new(model, 0.0, options)
        .and_then(|i| i.with_sparse_lu(SparseLuKind::Refactoring))
        .expect("the integrator");
    let n = integrator.model().n_unknowns();
    let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
    let t_end = 0.3;
    // The first steps size the LU's storage at its first pivoting factorisations.
    for _ in 0..20 {
        integrator.step(t_end).expect("a step");
    }
    let before = integrator.stats();
    let (steps, allocations) = counting::count(|| {
        let mut steps = 0;
        while integrator.t() < t_end {
            integrator.step(t_end).expect("a step");
            let t = integrator.t() - 0.5 * integrator.h_used();
            integrator
                .interpolate(t, &mut y, &mut yp)
                .expect("inside the step");
            steps += 1;
        }
        steps
    });
    let after = integrator.stats();
    // The window holds Jacobians and factorisations, not only steps that keep them, and
    // (this run being deterministic) the LU's fresh pivotings: before the LU refilled its
    // last structure's storage, they made 371 allocations here in 164 steps.
    assert!(steps > 50, "only {steps} steps");
    assert!(
        after.jacobian_evaluations > before.jacobian_evaluations
            && after.factorizations > before.factorizations,
        "no renewal in the counted window: {before:?} to {after:?}"
    );
    assert_eq!(allocations, 0, "{allocations} allocations in {steps} steps");
}
