//! The model description of each reference model against its model text, the same value for
//! the compiled and the interpreted model, and its unknowns' table consistent with its bodies,
//! bearings and constraints.

mod common;

use common::compiled;
use std::f64::consts::PI;
use std::path::Path;

use mbd_runtime::Model;
use mbd_runtime::contract::description::{
    Attachment, BearingId, BearingLaw, BodyId, BodyKind, BodyPart, ConstraintKind, Description,
    Faults, FrameId, JointKind, Level, UnknownOf,
};

fn interpreted(name: &str) -> Box<dyn Model> {
    let path = format!("models/{name}.mbd");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(&path))
        .unwrap_or_default();
    let model = mbd_compiler::check_source(&mbd_compiler::Source::new(path, text))
        .unwrap_or_else(|f| panic!("{}", f.render(mbd_compiler::Style::Plain)));
    let i = mbd_compiler::interpretable(&model).unwrap_or_else(|e| panic!("{e}"));
    Box::new(mbd_runtime::Assembled::new(i.layout, i.kernels).unwrap_or_else(|e| panic!("{e}")))
}

/// The compiled model's description, checked equal to the interpreted model's.
fn description(name: &str) -> Description {
    let (c, i) = (compiled(name), interpreted(name));
    let d = c
        .description()
        .expect("a compiled model has a description")
        .clone();
    assert_eq!(
        Some(&d),
        i.description(),
        "{name}: compiled and interpreted differ"
    );
    d
}

/// A compiled model's layout.
struct Layouts;

impl mbd_models::Assemble for Layouts {
    type Model = mbd_runtime::contract::Layout;
    fn assemble<K: mbd_runtime::contract::Kernels + 'static>(
        &self,
        layout: mbd_runtime::contract::Layout,
        _: K,
    ) -> Self::Model {
        layout
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

#[test]
fn every_unknown_belongs_where_its_group_says_and_compiled_equals_interpreted() {
    for name in mbd_models::COMPILED {
        let d = description(name);
        let model = compiled(name);
        assert_eq!(d.unknowns.len(), model.n_unknowns(), "{name}");
        let names: Vec<&str> = d.unknowns.iter().map(|u| &*u.name).collect();
        assert_eq!(names, model.unknown_names(), "{name}");
        for (b, body) in d.bodies.iter().enumerate() {
            let parts = [
                (body.unknowns.position(), BodyPart::Position),
                (body.unknowns.orientation(), BodyPart::Orientation),
                (body.unknowns.velocity(), BodyPart::Velocity),
                (body.unknowns.rates(), BodyPart::Rate),
            ];
            for (range, part) in parts {
                for (k, i) in range.enumerate() {
                    let of = UnknownOf::Body {
                        body: BodyId(b as u32),
                        part,
                        k: k as u8,
                    };
                    assert_eq!(d.unknowns[i].of, of, "{name}: unknown {i}");
                }
            }
        }
        for (b, bearing) in d.bearings.iter().enumerate() {
            for (stage, range) in bearing.states.iter().enumerate() {
                for (k, i) in range.clone().enumerate() {
                    let expected = format!(
                        "{}.{}.x{k}",
                        bearing.name,
                        mbd_runtime::contract::description::STAGES[stage]
                    );
                    assert_eq!(d.unknowns[i].name, expected, "{name}");
                    assert!(matches!(
                        d.unknowns[i].of,
                        UnknownOf::BearingState { bearing, .. } if bearing.index() == b
                    ));
                    assert!(
                        model.differential()[i],
                        "{name}: {expected} is differential"
                    );
                }
            }
            // The control signal, the amplifier's input: algebraic, right after the states.
            let u = bearing.control;
            assert_eq!(u, bearing.states[2].end, "{name}");
            assert_eq!(d.unknowns[u].name, format!("{}.control", bearing.name));
            assert_eq!(
                d.unknowns[u].of,
                UnknownOf::BearingControl {
                    bearing: BearingId(b as u32)
                }
            );
            assert!(
                !model.differential()[u],
                "{name}: {} is algebraic",
                bearing.name
            );
            // With a power loss, the hold (algebraic: the command, until the power loss), or
            // with a voltage limit, the coils' currents (differential), right after the
            // control signal.
            if let Some(h) = bearing.hold {
                assert_eq!(h, u + 1, "{name}");
                assert_eq!(d.unknowns[h].name, format!("{}.hold", bearing.name));
                assert_eq!(
                    d.unknowns[h].of,
                    UnknownOf::BearingHold {
                        bearing: BearingId(b as u32)
                    }
                );
                assert!(!model.differential()[h], "{name}: the hold is algebraic");
            }
            let after = u + 1 + bearing.hold.iter().count();
            assert!(
                bearing.coils.is_empty() || bearing.coils.start == after,
                "{name}"
            );
            for (k, i) in bearing.coils.clone().enumerate() {
                assert_eq!(
                    d.unknowns[i].of,
                    UnknownOf::BearingCoil {
                        bearing: BearingId(b as u32),
                        k: k as u8
                    }
                );
                assert!(model.differential()[i], "{name}: a coil is differential");
            }
        }
        let mut multipliers = 0;
        for (c, constraint) in d.constraints.iter().enumerate() {
            for (range, level) in [
                (constraint.mu.clone(), Level::Position),
                (constraint.eta.clone(), Level::Velocity),
            ] {
                for (k, i) in range.enumerate() {
                    multipliers += 1;
                    assert_eq!(
                        d.unknowns[i].of,
                        UnknownOf::Multiplier {
                            constraint: mbd_runtime::contract::description::ConstraintId(c as u32),
                            level,
                            k: k as u32,
                        },
                        "{name}: unknown {i}"
                    );
                }
            }
        }
        // Each bearing's states, its control signal and its hold.
        let states: usize = d
            .bearings
            .iter()
            .map(|b| {
                b.states.iter().map(|r| r.len()).sum::<usize>()
                    + 1
                    + b.hold.iter().count()
                    + b.coils.len()
            })
            .sum::<usize>()
            + d.touchdowns.iter().filter(|t| t.race.is_some()).count();
        assert_eq!(
            14 * d.bodies.len() + states + multipliers,
            d.unknowns.len(),
            "{name}: every unknown is in a group"
        );
        let outputs: Vec<&str> = d.outputs.iter().map(|o| &*o.name).collect();
        assert_eq!(outputs, model.output_names(), "{name}");
    }
}

/// `models/maglev_pump.mbd`: a casing and an 18-node rotor; five bearing axes on the casing;
/// the deck frame; the spin set by `speed_rpm`.
#[test]
fn the_pumps_description_is_its_model_text() {
    let d = description("maglev_pump");
    assert_eq!(d.model, "maglev_pump");
    let params: Vec<&str> = d.params.iter().map(|p| &*p.name).collect();
    assert_eq!(
        params,
        [
            "speed_rpm",
            "roll",
            "pitch",
            "deck_freq",
            "deck_start",
            "power_loss_at",
            "coil_tau",
            "Kp",
            "Ki",
            "Ti",
            "Kd",
            "Td",
            "deck_ramp",
            "heading",
            "pivot_depth",
            "sea_roll",
            "sea_pitch",
            "sea_heave",
            "sea_roll_period",
            "sea_wave_period",
            "sea_seed"
        ]
    );
    let speed = &d.params[0];
    assert_eq!(
        (speed.default, &*speed.unit, &*speed.doc),
        (3000.0, "rpm", "The rotor's speed.")
    );
    // The deck moves with t (its motion is Eq. 22's, zero at the default amplitudes);
    // ground does not.
    let frames: Vec<(&str, bool)> = d.frames.iter().map(|f| (&*f.name, f.moving)).collect();
    assert_eq!(frames, [("ground", false), ("deck", true)]);
    // Its irregular sea: a JONSWAP signal per degree of freedom, each with its seven data.
    let signals: Vec<(&str, usize)> = d
        .signals
        .iter()
        .map(|s| (&*s.name, s.law.slots()))
        .collect();
    assert_eq!(
        signals,
        [("roll_sea", 7), ("pitch_sea", 7), ("heave_sea", 7)]
    );

    // The rotor: sections of 0.15, 0.25, 0.25, 0.13 and 0.02 m in 3, 5, 5, 3 and 1
    // elements, so nodes every 0.05 m to 0.65, then every 0.13/3 m to 0.78, then 0.80: 18.
    assert_eq!(d.shafts.len(), 1);
    let rotor = &d.shafts[0];
    assert_eq!(rotor.name, "rotor");
    assert_eq!(
        (rotor.start, rotor.axis),
        ([-0.4, 0.0, 0.0], [1.0, 0.0, 0.0])
    );
    let mut expected = vec![0.0];
    for (length, elements) in [(0.15, 3), (0.25, 5), (0.25, 5), (0.13, 3), (0.02, 1)] {
        let start = *expected.last().unwrap_or(&0.0);
        expected.extend((1..=elements).map(|k| start + length * k as f64 / elements as f64));
    }
    assert_eq!(rotor.nodes.len(), 18);
    for (node, x) in rotor.nodes.iter().zip(&expected) {
        assert!(close(node.x, *x), "node at {} against {x}", node.x);
        let body = &d[node.body];
        assert_eq!(
            body.kind,
            BodyKind::ShaftNode {
                shaft: mbd_runtime::contract::description::ShaftId(0),
                node: rotor.nodes.iter().position(|n| n == node).unwrap_or(0) as u32,
            }
        );
    }
    let sections: Vec<(f64, f64, u32)> = rotor
        .sections
        .iter()
        .map(|s| (s.length, s.diameter, s.elements))
        .collect();
    for (got, want) in sections.iter().zip([
        (0.15, 0.05, 3),
        (0.25, 0.05, 5),
        (0.25, 0.05, 5),
        (0.13, 0.05, 3),
        (0.02, 0.05, 1),
    ]) {
        assert!(
            close(got.0, want.0) && got.1 == want.1 && got.2 == want.2,
            "{got:?}"
        );
    }
    // Disks at 0, 0.15, 0.40, 0.65 and 0.78 m: nodes 0, 3, 8, 13 and 16.
    let disks: Vec<(&str, u32, f64)> = rotor
        .disks
        .iter()
        .map(|k| (&*k.name, k.node, k.mass))
        .collect();
    assert_eq!(
        disks,
        [
            ("impeller", 0, 5.0),
            ("front_journal", 3, 3.0),
            ("motor", 8, 15.0),
            ("back_journal", 13, 3.0),
            ("collar", 16, 2.0)
        ]
    );
    // spin = speed_rpm * 2*pi/60: 314.16 rad/s at 3000 rpm, 2π/60 per rpm.
    let spin = rotor.spin;
    assert!(close(spin.rate, 3000.0 * 2.0 * PI / 60.0));
    let by = spin.param.expect("the spin is set by a param");
    assert_eq!(d[by.param].name, "speed_rpm");
    assert!(close(by.slope, 2.0 * PI / 60.0) && by.offset.abs() < 1e-12);
    assert_eq!(d.spin_params(), [by.param]);
    for node in rotor.nodes.iter() {
        let w = d[node.body].initial_spin;
        assert!(
            close(w[0], spin.rate) && w[1].abs() < 1e-9 && w[2].abs() < 1e-9,
            "{w:?}"
        );
    }

    // Bearings: the journals' two axes each and the collar's thrust axis, on the casing.
    let casing = BodyId(0);
    assert_eq!(d[casing].name, "casing");
    assert_eq!(d[casing].kind, BodyKind::Rigid);
    let node = |k: usize| Attachment::Body(rotor.nodes[k].body);
    let expected = [
        ("amb_front_y", 3, [-0.25, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ("amb_front_z", 3, [-0.25, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("amb_back_y", 13, [0.25, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ("amb_back_z", 13, [0.25, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("amb_axial", 16, [0.38, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    assert_eq!(d.bearings.len(), expected.len());
    for (b, (name, rotor_node, stator_point, axis)) in d.bearings.iter().zip(expected) {
        assert_eq!(b.name, name);
        assert_eq!(b.law, BearingLaw::Nonlinear);
        assert_eq!((b.rotor.on, b.rotor.point), (node(rotor_node), [0.0; 3]));
        assert_eq!(b.stator.on, Attachment::Body(casing));
        assert_eq!((b.stator.point, b.axis), (stator_point, axis));
        assert_eq!((b.air_gap, b.clearance), (Some(0.5e-3), Some(0.25e-3)));
        // The PID's two states; the sensor and the amplifier are gains. Then the control
        // signal.
        let orders: Vec<usize> = b.states.iter().map(|r| r.len()).collect();
        assert_eq!(orders, [0, 2, 0], "{name}");
        assert_eq!(b.control, b.states[1].end, "{name}");
    }

    // The unbalances, on the impeller's and the motor's nodes; the layout's instance of each
    // is the unbalance's.
    let unbalances: Vec<(&str, BodyId)> = d.unbalances.iter().map(|u| (&*u.name, u.body)).collect();
    assert_eq!(
        unbalances,
        [
            ("impeller_unbalance", rotor.nodes[0].body),
            ("motor_unbalance", rotor.nodes[8].body)
        ]
    );
    let layout = mbd_models::compiled("maglev_pump", &Layouts).expect("compiled");
    assert_eq!(layout.unbalances.len(), 2);
    for (&k, u) in layout.unbalances.iter().zip(d.unbalances.iter()) {
        let owner = layout.instance_owner(k).unwrap_or_default();
        assert!(
            owner.starts_with(&format!("unbalance `{}`", u.name)),
            "{owner}"
        );
    }

    // No joints: one unit-quaternion constraint per body.
    assert_eq!(d.bodies.len(), 19);
    assert!(d.constraints.iter().enumerate().all(|(i, c)| {
        c.kind == ConstraintKind::UnitQuaternion(BodyId(i as u32)) && c.mu.len() == 1
    }));
    // Each touchdown bearing's outputs, then the model's `output` items.
    let outputs: Vec<(String, &str)> = d
        .outputs
        .iter()
        .map(|o| (o.name.to_string(), &*o.unit))
        .collect();
    let touchdowns = ["td_front", "td_back", "td_axial"];
    let mut expected: Vec<(String, &str)> = touchdowns
        .iter()
        .flat_map(|td| {
            mbd_runtime::contract::description::TOUCHDOWN_OUTPUTS
                .iter()
                .map(move |(name, unit)| (format!("{td}.{name}"), *unit))
        })
        .collect();
    expected.extend(
        [
            ("front_y", "m"),
            ("front_z", "m"),
            ("back_y", "m"),
            ("back_z", "m"),
            ("axial", "m"),
            ("front_r", "m"),
            ("back_r", "m"),
            ("i_front_z", "A"),
            ("i_back_z", "A"),
            ("casing_z", "m"),
            ("rotor_spin", "rad/s"),
        ]
        .map(|(n, u)| (n.to_string(), u)),
    );
    assert_eq!(outputs, expected);
    let names: Vec<&str> = d.touchdowns.iter().map(|t| &*t.name).collect();
    assert_eq!(names, touchdowns);
    assert!(
        d.touchdowns
            .iter()
            .all(|t| t.race.is_some() && t.clearance == 0.25e-3)
    );
}

/// `models/rotating_cantilever.mbd`: a 20-element shaft clamped to a hub that turns at
/// `spin` rev/s, its nodes started at the hub's speed 2π·spin rad/s.
#[test]
fn the_cantilevers_description_is_its_model_text() {
    let d = description("rotating_cantilever");
    let beam = &d.shafts[0];
    assert_eq!(beam.nodes.len(), 21);
    assert!(close(beam.nodes[20].x, 1.5));
    let by = beam.spin.param.expect("set by `spin`");
    assert_eq!(d[by.param].name, "spin");
    assert!(close(by.slope, 2.0 * PI) && close(beam.spin.rate, 2.0 * PI * 7.0));
    assert_eq!(d[FrameId(1)].name, "hub");
    assert!(d[FrameId(1)].moving);
    let clamp = d.constraints.iter().find(|c| c.name == "clamp");
    assert_eq!(
        clamp.map(|c| (c.kind, c.mu.len())),
        Some((ConstraintKind::Joint(JointKind::Fixed), 6))
    );
    let units: Vec<&str> = d.outputs.iter().map(|o| &*o.unit).collect();
    assert_eq!(units, ["m", "m"]);
}

/// `models/sdof_amb.mbd`: one body on a prismatic joint, one linear-law bearing to ground.
#[test]
fn the_sdof_bearings_description_is_its_model_text() {
    let d = description("sdof_amb");
    assert!(d.shafts.is_empty() && d.spin_params().is_empty());
    assert_eq!(d.spinning_bodies().count(), 0);
    let amb = &d.bearings[0];
    assert_eq!((amb.law, amb.axis), (BearingLaw::Linear, [1.0, 0.0, 0.0]));
    assert_eq!(amb.stator.on, Attachment::Frame(FrameId(0)));
    assert_eq!((amb.air_gap, amb.clearance), (None, None));
    let slide = d.constraints.iter().find(|c| c.name == "slide");
    assert_eq!(
        slide.map(|c| c.kind),
        Some(ConstraintKind::Joint(JointKind::Prismatic))
    );
    assert_eq!(amb.faults, Faults::default());
    assert_eq!((amb.hold, amb.roots.clone()), (None, 0..0));
    assert!(amb.coils.is_empty());
    let units: Vec<&str> = d.outputs.iter().map(|o| &*o.unit).collect();
    assert_eq!(units, ["m", "A", "N"]);
}

/// `models/amb_faults.mbd`: a nonlinear bearing with every fault and limit, its fault times
/// params, its coils' currents unknowns, and a radial touchdown bearing.
#[test]
fn the_failing_bearings_description_is_its_model_text() {
    let d = description("amb_faults");
    let amb = &d.bearings[0];
    assert_eq!(
        (amb.law, amb.axis),
        (BearingLaw::Nonlinear, [0.0, 0.0, 1.0])
    );
    let faults = Faults {
        power_loss: Some(0.05),
        coil_time_constant: 0.005,
        max_current: Some(14.0),
        max_voltage: Some(60.0),
        coil_inductance: Some(0.02),
        coil_resistance: 1.0,
        current_bandwidth: Some(6283.0),
        sensor_failure: Some(1.0),
    };
    assert_eq!(amb.faults, faults);
    // The PID's two states, the control signal, then the coils' currents, differential (they
    // hold themselves at the power loss: no hold).
    assert_eq!(amb.control, amb.states[1].end);
    assert_eq!(amb.hold, None);
    assert_eq!(amb.coils, amb.control + 1..amb.control + 3);
    for (k, (i, name)) in amb
        .coils
        .clone()
        .zip(["amb.coil+", "amb.coil-"])
        .enumerate()
    {
        assert_eq!(d.unknowns[i].name, name);
        assert_eq!(
            d.unknowns[i].of,
            UnknownOf::BearingCoil {
                bearing: BearingId(0),
                k: k as u8
            }
        );
        assert!(compiled("amb_faults").differential()[i]);
    }
    let roots: Vec<(&str, &str)> = d.roots.iter().map(|r| (&*r.name, &*r.item)).collect();
    assert_eq!(
        roots,
        [
            ("amb.power_loss", "amb"),
            ("amb.sensor_failure", "amb"),
            ("amb.saturation+", "amb"),
            ("amb.cutoff+", "amb"),
            ("amb.saturation-", "amb"),
            ("amb.cutoff-", "amb"),
            ("amb.voltage_up+", "amb"),
            ("amb.voltage_down+", "amb"),
            ("amb.voltage_up-", "amb"),
            ("amb.voltage_down-", "amb"),
            ("landing.contact+", "landing"),
            ("landing.contact-", "landing"),
        ]
    );
    assert_eq!(amb.roots, 0..10);
    assert_eq!(d.touchdowns[0].roots, 10..12);
    let params: Vec<&str> = d.params.iter().map(|p| &*p.name).collect();
    assert_eq!(params, ["m", "t_power", "tau", "t_sensor"]);
}
