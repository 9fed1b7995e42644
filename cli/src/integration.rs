//! How a model is integrated: the method, the unknowns a spinning rotor and a moving base are
//! integrated in, Radau IIA's renewals and the sparse LU; the flags that choose them
//! (`mbd simulate`, `mbd pump`), and the choice `mbd simulate` makes from the model's
//! description when the flags leave it open ([`Plan::choose`]).

use mbd_runtime::contract::description::body_angular_velocity;
use mbd_runtime::{
    CoRotating, Method, Model, RadauCosts, RadauOptionError, RadauOptions, SparseLuKind, Spin,
};

/// `--method`: the integrator's method.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodArg {
    /// Variable-order BDF (orders 1-5) after SUNDIALS IDA.
    Bdf,
    /// Radau IIA of order 5 after RADAU5: L-stable, fewer but costlier steps.
    Radau,
}

/// `--frame`: the unknowns a spinning rotor's quaternions are integrated in.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    /// Relative to the rotor's steady spin (`mbd_runtime::CoRotating`): the iteration matrix
    /// stays valid over many steps. The same solution: an exact change of unknowns.
    CoRotating,
    /// As the model states them, turning with the rotor.
    Inertial,
}

/// `--lu`: the sparse LU variants (`mbd_runtime::SparseLuKind`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lu {
    /// Supernodal: dense kernels on the factors' blocks; allocates in each factorisation.
    Supernodal,
    /// Simplicial: column by column; refactorises without allocating.
    Simplicial,
    /// Refactoring: keeps the pivot order of its last pivoting factorisation while those
    /// pivots pass the threshold test; solves by rows.
    Refactoring,
}

impl From<Lu> for SparseLuKind {
    fn from(lu: Lu) -> SparseLuKind {
        match lu {
            Lu::Supernodal => SparseLuKind::Supernodal,
            Lu::Simplicial => SparseLuKind::Simplicial,
            Lu::Refactoring => SparseLuKind::Refactoring,
        }
    }
}

/// What renewing Radau's iteration matrices costs on the pump in co-rotating unknowns, in
/// Newton iterations: instructions per event by least squares over five whole runs of the
/// decks with different rules (`valgrind --tool=cachegrind`; the fit is within 4 M of each
/// run's 13–21 G): an iteration 0.75 M, a factorisation pair 3.5 M (4.7 iterations), a step's
/// own work 0.26 M; a Jacobian, from one evaluation of the pump's parts
/// (`Model::jacobian_parts`), 2.25 M on the pitching and on the rolling deck once the rest is
/// taken off (3.0; 5.0 M when it took four evaluations). The steps and the gaps' errors
/// hardly change with these values (5 and 2.3 gave the same within 1 %).
pub const ROTOR_COSTS: RadauCosts = RadauCosts {
    factorisation: 4.7,
    jacobian: 3.0,
};

/// Radau IIA's renewals in co-rotating unknowns, where a Jacobian stays good over many steps:
/// keep it while Newton contracts by 0.1 (RADAU5's advice for costly Jacobians: 29 Jacobians
/// and 241 factorisations instead of 352 and 693 in the pump's first second), keep the step
/// while the proposed one is within [0.9, 2] of it, each only until keeping it has cost more
/// Newton iterations than renewing it would ([`ROTOR_COSTS`]). Each kept step then passes the
/// error test by the proposal's safety factor ((0.84/0.9)^4 = 0.77 at two iterations).
pub const ROTOR_RADAU: RadauOptions = RadauOptions {
    jacobian_reuse: 0.1,
    keep_step: [0.9, 2.0],
    costs: Some(ROTOR_COSTS),
};

/// `m` with every body that spins at t = 0 integrated relative to its spin, and, with
/// `carrier`, every body relative to that frame of the model (a moving base: the iteration
/// matrix then turns with neither); the model's description says which unknowns are whose
/// ([`CoRotating::described`]).
pub fn co_rotating(m: Box<dyn Model>, carrier: Option<&str>) -> Result<Box<dyn Model>, String> {
    Ok(Box::new(
        CoRotating::described(m, carrier).map_err(|e| e.to_string())?,
    ))
}

/// The model's slowest oscillation at its initial values, rad/s: the smallest |λ| of the
/// eigenvalues of its linearisation at t = 0 (in co-rotating unknowns when bodies spin) that
/// oscillate (damping ratio −Re λ/|λ| below 0.995) and lie above 0.01 rad/s (a free rotation,
/// such as a rotor's spin angle, gives a zero pair). `None` for a model with no such mode
/// below 1e4 rad/s (above, the index-2 part's spurious eigenvalues). The eigenvalues are
/// those nearest the shift 0.37 (no eigenvalue, [`mbd_runtime::linearise::nearest`]: a sparse
/// LU and a Krylov–Schur iteration, so that the search costs in proportion to the model's
/// size), 16 at first and twice as many until every eigenvalue nearer the shift than the
/// slowest oscillation found is among them.
pub fn slowest_mode(model: &dyn Model) -> Result<Option<f64>, String> {
    const SHIFT: f64 = 0.37;
    const BOUND: f64 = 1e4;
    let (y, yp) = model
        .initial(0.0)
        .map_err(|e| format!("the initial values: {e}"))?;
    let n = model.n_unknowns();
    let mut count = 16;
    loop {
        let near = mbd_runtime::linearise::nearest(model, 0.0, &y, &yp, SHIFT, count)
            .map_err(|e| format!("the linearisation: {e}"))?;
        let floor = near.zero.max(1e-2);
        let slowest = near
            .eigenvalues
            .iter()
            .filter(|l| l.im > 0.1 * l.norm() && l.norm() > floor && l.norm() <= BOUND)
            .map(|l| l.norm())
            .fold(f64::INFINITY, f64::min);
        // An oscillation not found lies at |λ − σ| ≥ radius, so |λ| ≥ radius − σ.
        let covered = slowest.is_finite() && slowest + SHIFT <= near.radius;
        if covered || near.radius > BOUND + SHIFT || count >= n {
            return Ok(slowest.is_finite().then_some(slowest));
        }
        count *= 2;
    }
}

/// What the choice of [`Plan::choose`] rests on: the model's rotors, the frames that carry
/// them during the run, its slowest oscillation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Traits {
    /// The rotors: the bodies that spin at the model's initial values faster than its slowest
    /// oscillation (so that the spin, not the motion the integrator resolves, turns the
    /// iteration matrix), or, in a model with no oscillation, every body that spins.
    pub spinning: Vec<String>,
    /// The frames that move between 0 and the run's end but turn at most a tenth as fast as
    /// the slowest spin: bases the rotor rides on (a ship's deck), not hubs that drive it.
    pub bases: Vec<String>,
    /// For a model whose bodies spin: its slowest oscillation, rad/s ([`slowest_mode`]).
    pub slowest_mode: Option<f64>,
    /// What could not be found out, for the plan's reasons (a linearisation that failed).
    pub notes: Vec<String>,
}

impl Traits {
    /// The traits of `model` over a run to `t_end`, from its description, its initial values
    /// (after the params are set), its frames' motion at 65 times in [0, t_end] (their poses
    /// and angular rates), and if a body spins its linearisation at t = 0 (a linearisation that
    /// fails leaves no slowest mode and a note). A model without a description has none.
    pub fn of(model: &dyn Model, t_end: f64) -> Result<Traits, String> {
        let Some(description) = model.description() else {
            return Ok(Traits::default());
        };
        let (y0, _) = model
            .initial(0.0)
            .map_err(|e| format!("the initial values: {e}"))?;
        let spins: Vec<(String, f64)> = description
            .bodies
            .iter()
            .filter_map(|b| {
                let (l, w) = (b.unknowns.orientation(), b.unknowns.rates());
                let spin = Spin::from_initial(&y0, l.start, w.start)?;
                Some((b.name.to_string(), spin.omega))
            })
            .collect();
        let (mut notes, mut slowest_mode) = (Vec::new(), None);
        if !spins.is_empty() {
            match self::slowest_mode(model) {
                Ok(mode) => slowest_mode = mode,
                Err(e) => notes.push(format!("no slowest mode: {e}")),
            }
        }
        // Over every spinning body: a hub that drives a slow rotor is no base either.
        let slowest_spin = spins.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        let spins: Vec<(String, f64)> = spins
            .into_iter()
            .filter(|s| slowest_mode.is_none_or(|mode| s.1 > mode))
            .collect();
        let frames = description.frames.len();
        let mut motion = vec![0.0; 21 * frames];
        model.frame_motion(0.0, &mut motion);
        let start = motion.clone();
        let mut changes = vec![false; frames];
        let mut rates = vec![0.0f64; frames];
        for k in 0..=64 {
            model.frame_motion(t_end * k as f64 / 64.0, &mut motion);
            for f in 0..frames {
                let at = 21 * f..21 * f + 21;
                // A pose that changes, or a frame at rest only at the sampled times.
                changes[f] |= motion[at.clone()] != start[at.clone()]
                    || motion[21 * f + 7..21 * f + 21].iter().any(|v| *v != 0.0);
                let q = std::array::from_fn(|k| motion[21 * f + 3 + k]);
                let qd = std::array::from_fn(|k| motion[21 * f + 10 + k]);
                let omega = body_angular_velocity(q, qd);
                rates[f] = rates[f].max(omega.iter().map(|w| w * w).sum::<f64>().sqrt());
            }
        }
        let bases = description
            .frames
            .iter()
            .enumerate()
            .filter(|&(f, frame)| frame.moving && changes[f] && rates[f] <= 0.1 * slowest_spin)
            .map(|(_, frame)| frame.name.to_string())
            .collect();
        Ok(Traits {
            spinning: spins.into_iter().map(|s| s.0).collect(),
            bases,
            slowest_mode,
            notes,
        })
    }
}

/// What the flags of `mbd simulate` fix; `None` leaves the choice to [`Plan::choose`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Choices {
    /// `--method`.
    pub method: Option<MethodArg>,
    /// `--frame`.
    pub frame: Option<Frame>,
    /// `--relative-to` (`ground`: the world's positions).
    pub relative_to: Option<String>,
    /// `--jacobian-reuse`.
    pub jacobian_reuse: Option<f64>,
    /// `--keep-step`.
    pub keep_step: Option<[f64; 2]>,
    /// `--costs`.
    pub costs: Option<RadauCosts>,
    /// `--lu`.
    pub lu: Option<Lu>,
    /// `--atol`.
    pub atol: f64,
    /// `--rate-atol`.
    pub rate_atol: Option<f64>,
}

/// How a model is integrated.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The method, with its options.
    pub method: Method,
    /// The unknowns of spinning bodies.
    pub frame: Frame,
    /// The frame every body is integrated relative to, if any.
    pub carrier: Option<String>,
    /// The sparse LU, if not the runtime's default.
    pub lu: Option<Lu>,
    /// The velocities' absolute tolerance, if not `atol` (`Tolerance::with_rates`).
    pub rate_atol: Option<f64>,
    /// What the model's traits decided, for the line printed before the run.
    pub why: Vec<String>,
}

impl Plan {
    /// The plan of the flags, and for what they leave open, what suits a model of these
    /// traits: a model with rotors ([`Traits::spinning`]) integrates with Radau IIA in
    /// co-rotating unknowns ([`ROTOR_RADAU`], the refactoring sparse LU), relative to its base
    /// when it has exactly one ([`Traits::bases`]: a moving deck, not a hub that turns with
    /// the rotor), its velocities held to atol times its slowest oscillation (a velocity error
    /// δv in a motion at ω moves its position by δv/ω: `mbd pump`'s rule); any other with BDF
    /// in the model's unknowns. On the maglev pump the
    /// first takes 38-51x fewer steps than BDF and 2.3x fewer than Radau IIA in the model's
    /// unknowns, with a thousandth of the latter's Jacobians (`docs/performance.md`).
    pub fn choose(traits: &Traits, flags: &Choices) -> Result<Plan, String> {
        let rotor = !traits.spinning.is_empty();
        let mut why = traits.notes.clone();
        if rotor {
            let what = match traits.spinning.len() {
                1 => format!("`{}` spins", traits.spinning[0]),
                n => format!("{n} bodies spin"),
            };
            why.push(match traits.slowest_mode {
                Some(mode) => format!("{what} faster than the slowest mode ({mode:.3} rad/s)"),
                None => format!("{what} at t = 0"),
            });
        }
        let method = flags.method.unwrap_or(if rotor {
            MethodArg::Radau
        } else {
            MethodArg::Bdf
        });
        let frame = flags.frame.unwrap_or(if rotor {
            Frame::CoRotating
        } else {
            Frame::Inertial
        });
        let carrier = match (&flags.relative_to, frame) {
            (Some(f), Frame::CoRotating) if f == "ground" => None,
            (Some(f), Frame::CoRotating) => Some(f.clone()),
            (Some(_), Frame::Inertial) => {
                return Err("--relative-to needs --frame co-rotating".to_string());
            }
            (None, Frame::CoRotating) => match traits.bases.as_slice() {
                [one] => {
                    why.push(format!("frame `{one}` moves"));
                    Some(one.clone())
                }
                _ => None,
            },
            (None, Frame::Inertial) => None,
        };
        let radau_flags = [
            ("--jacobian-reuse", flags.jacobian_reuse.is_some()),
            ("--keep-step", flags.keep_step.is_some()),
            ("--costs", flags.costs.is_some()),
        ];
        let method = match method {
            MethodArg::Bdf => {
                // Radau IIA's renewal flags would be ignored by BDF, which renews by its own
                // rules.
                if let Some((flag, _)) = radau_flags.iter().find(|(_, set)| *set) {
                    return Err(format!(
                        "{flag} applies to --method radau; BDF renews its step and Jacobian by \
                         its own rules"
                    ));
                }
                Method::bdf()
            }
            MethodArg::Radau => {
                let base = if frame == Frame::CoRotating {
                    ROTOR_RADAU
                } else {
                    RadauOptions::default()
                };
                let radau = RadauOptions {
                    jacobian_reuse: flags.jacobian_reuse.unwrap_or(base.jacobian_reuse),
                    keep_step: flags.keep_step.unwrap_or(base.keep_step),
                    costs: flags.costs.or(base.costs),
                };
                validate(&radau)?;
                Method::Radau5(radau)
            }
        };
        let lu = flags
            .lu
            .or((rotor && method.is_radau()).then_some(Lu::Refactoring));
        let rate_atol = flags.rate_atol.or(match (rotor, traits.slowest_mode) {
            (true, Some(omega)) => {
                why.push(format!("slowest mode {omega:.3} rad/s"));
                Some(flags.atol * omega)
            }
            _ => None,
        });
        Ok(Plan {
            method,
            frame,
            carrier,
            lu,
            rate_atol,
            why,
        })
    }

    /// One line: what the run integrates with, and why.
    pub fn describe(&self) -> String {
        let method = match self.method {
            Method::Bdf(_) => "BDF".to_string(),
            Method::Radau5(r) => {
                let costs = r.costs.map_or(String::new(), |c| {
                    format!(", renewal costs {},{}", c.factorisation, c.jacobian)
                });
                format!(
                    "Radau IIA (Jacobian reuse {}, step window {},{}{costs})",
                    r.jacobian_reuse, r.keep_step[0], r.keep_step[1]
                )
            }
        };
        let unknowns = match (self.frame, &self.carrier) {
            (Frame::Inertial, _) => "the model's unknowns".to_string(),
            (Frame::CoRotating, None) => "co-rotating unknowns".to_string(),
            (Frame::CoRotating, Some(f)) => format!("co-rotating unknowns relative to `{f}`"),
        };
        let lu = self
            .lu
            .map_or(String::new(), |lu| format!(", {lu:?} LU").to_lowercase());
        let lu = match self.rate_atol {
            Some(v) => format!("{lu}, velocities' atol {v:.3e}"),
            None => lu,
        };
        let why = if self.why.is_empty() {
            String::new()
        } else {
            format!(" ({})", self.why.join(", "))
        };
        format!("integrating with {method} in {unknowns}{lu}{why}")
    }
}

/// Radau IIA's options as the flags set them, or why one is refused, named by its flag.
fn validate(radau: &RadauOptions) -> Result<(), String> {
    radau.check().map_err(|e| match e {
        RadauOptionError::JacobianReuse(v) => {
            format!("--jacobian-reuse must be in [0, 1), got {v}")
        }
        RadauOptionError::KeepStep([lo, hi]) => {
            format!("--keep-step must be LO,HI with 0 < LO <= 1 <= HI (finite), got {lo},{hi}")
        }
        RadauOptionError::Costs(c) => format!(
            "--costs must be F,J with F >= 0 and J >= 0 (Newton iterations), got {},{}",
            c.factorisation, c.jacobian
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotor(moving: &[&str]) -> Traits {
        Traits {
            spinning: vec!["rotor[0]".into(), "rotor[1]".into()],
            bases: moving.iter().map(|f| f.to_string()).collect(),
            slowest_mode: Some(50.0),
            notes: Vec::new(),
        }
    }

    /// No flags, atol 1e-8.
    fn defaults() -> Choices {
        Choices {
            atol: 1e-8,
            ..Choices::default()
        }
    }

    /// A model with rotors gets Radau IIA in co-rotating unknowns with the rotor's renewals and
    /// the refactoring LU, relative to its one moving frame; a model at rest BDF as it is.
    #[test]
    fn the_plan_follows_the_model() {
        let plan = Plan::choose(&rotor(&["deck"]), &defaults()).unwrap();
        assert_eq!(
            (plan.method, plan.frame, plan.carrier.as_deref(), plan.lu),
            (
                Method::Radau5(ROTOR_RADAU),
                Frame::CoRotating,
                Some("deck"),
                Some(Lu::Refactoring)
            )
        );
        assert_eq!(plan.rate_atol, Some(1e-8 * 50.0));
        assert_eq!(
            plan.why,
            [
                "2 bodies spin faster than the slowest mode (50.000 rad/s)",
                "frame `deck` moves",
                "slowest mode 50.000 rad/s"
            ]
        );
        let two = Plan::choose(&rotor(&["a", "b"]), &defaults()).unwrap();
        assert_eq!(two.carrier, None, "no one base to carry the bodies");
        let still = Plan::choose(&Traits::default(), &defaults()).unwrap();
        assert_eq!(
            (
                still.method,
                still.frame,
                still.carrier,
                still.lu,
                still.rate_atol
            ),
            (Method::bdf(), Frame::Inertial, None, None, None)
        );
    }

    /// Flags override the model's choice, and a flag the chosen method would ignore is
    /// refused with the reason.
    #[test]
    fn flags_override_the_choice() {
        let flags = Choices {
            method: Some(MethodArg::Bdf),
            rate_atol: Some(1e-6),
            ..defaults()
        };
        let plan = Plan::choose(&rotor(&[]), &flags).unwrap();
        assert_eq!(
            (plan.method, plan.frame, plan.rate_atol),
            (Method::bdf(), Frame::CoRotating, Some(1e-6))
        );
        let flags = Choices {
            frame: Some(Frame::Inertial),
            jacobian_reuse: Some(0.5),
            ..defaults()
        };
        let plan = Plan::choose(&rotor(&["deck"]), &flags).unwrap();
        let expected = RadauOptions {
            jacobian_reuse: 0.5,
            ..RadauOptions::default()
        };
        assert_eq!(
            (plan.method, plan.carrier),
            (Method::Radau5(expected), None)
        );
        let flags = Choices {
            relative_to: Some("ground".into()),
            ..defaults()
        };
        assert_eq!(
            Plan::choose(&rotor(&["deck"]), &flags).unwrap().carrier,
            None
        );
        let flags = Choices {
            costs: Some(RadauCosts {
                factorisation: 1.0,
                jacobian: 1.0,
            }),
            ..defaults()
        };
        let refused = Plan::choose(&Traits::default(), &flags).unwrap_err();
        assert!(
            refused.contains("--costs applies to --method radau"),
            "{refused}"
        );
        let flags = Choices {
            frame: Some(Frame::Inertial),
            relative_to: Some("deck".into()),
            ..defaults()
        };
        assert!(Plan::choose(&rotor(&[]), &flags).is_err());
    }
}
