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

use mbd_cli::studies::pump::{CASES, Settings, case_model, options};
use mbd_runtime::{Integrator, Model};

#[test]
fn the_pump_study_step_loop_does_not_allocate() {
    let (v, allocations) = counting::count(|| vec![1u8; 10]);
    assert_eq!((v.len(), allocations), (10, 1), "the counter counts");
    // The pitching deck from t = 0.05 s as the rotor lifts off, ramped up over 1 s (a quicker
    // one drives the rotor onto its thrust touchdown bearing sooner): the counted steps, to
    // 1 s, see its motion, and with it the carrier's transforms and renewals, and the
    // touchdown bearings' roots scanned at every step while they are far from zero. (Near a
    // contact, a step whose roots it samples inside allocates its samples: the thrust
    // bearing's gap nears its clearance as the ramp ends at 1.05 s, its first contact is at
    // 1.081 s.) Model, options and LU as the study builds them.
    let settings = Settings {
        settle: 0.05,
        ramp: 1.0,
        ..Settings::default()
    };
    let pitching = CASES[1];
    assert_eq!(pitching.name, "pitching");
    let model = case_model(pitching, &settings).expect("the study's pump");
    let options = options(&settings, &*model);
    let mut integrator = Integrator::new(model, 0.0, options)
        .and_then(|i| i.with_sparse_lu(settings.lu))
        .expect("the integrator");
    let n = integrator.model().n_unknowns();
    let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
    // The lift-off's steps size the LU's storage. A fresh pivoting whose factors outgrow
    // every earlier one's grows it (faer's and the kept structure's, by doubling); in this
    // deterministic run the last such growth is at 0.26 s.
    let (warm_up, t_end) = (0.3, 1.0);
    while integrator.t() < warm_up {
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
    // last structure's storage, they made 371 allocations in 164 steps of the lift-off.
    assert!(steps > 50, "only {steps} steps");
    assert!(
        after.jacobian_evaluations > before.jacobian_evaluations
            && after.factorizations > before.factorizations,
        "no renewal in the counted window: {before:?} to {after:?}"
    );
    assert_eq!(allocations, 0, "{allocations} allocations in {steps} steps");
}
