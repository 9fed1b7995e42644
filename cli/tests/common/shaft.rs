//! A model of a flexible rotor for the scaling bench and tests: a steel shaft of `elements`
//! Timoshenko elements (1 m long, 50 mm in diameter) with a disk and its unbalance at
//! mid-span, on two radial magnetic bearings at its ends (two axes each, Table 1's PID loop and
//! the linear force law) and a thrust bearing, under gravity, spinning at 12000 rpm (above the slowest mode, so that `mbd simulate` treats it as a rotor). Only the
//! number of elements changes with `elements`; it must be even (the disk sits on the middle
//! node).

/// The model's text, named `shaft_<elements>`.
pub fn shaft_model(elements: usize) -> String {
    assert!(
        elements >= 2 && elements.is_multiple_of(2),
        "an even number of elements"
    );
    let half = elements / 2;
    let mut text = format!(
        "\
model shaft_{elements}

/// The rotor's speed.
param speed_rpm = 12000 {{ unit = \"rpm\" }}
transfer pid = 0.25 + 5/(1 + 1.5915*s) + 0.001*s/(1 + 0.0016*s)

material steel {{ E = 2.1e11, G = 8.1e10, rho = 7850 }}

shaft rotor {{
  material = steel
  start    = [0, 0, 0]
  axis     = [1, 0, 0]
  section {{ length = 0.5, diameter = 0.05, elements = {half} }}
  section {{ length = 0.5, diameter = 0.05, elements = {half} }}
  disk wheel @ 0.5 {{ mass = 10, ip = 0.05, id = 0.03 }}
  damping  = 1e-5
  spin     = speed_rpm * 2*pi/60
}}

unbalance wheel_unbalance on wheel {{ amount = 1e-4 }}
"
    );
    let bearings = [
        ("front_y", "0", "[0, 0, 0]", "[0, 1, 0]"),
        ("front_z", "0", "[0, 0, 0]", "[0, 0, 1]"),
        ("back_y", "1", "[1, 0, 0]", "[0, 1, 0]"),
        ("back_z", "1", "[1, 0, 0]", "[0, 0, 1]"),
        ("axial", "1", "[1, 0, 0]", "[1, 0, 0]"),
    ];
    for (name, at, stator, axis) in bearings {
        text.push_str(&format!(
            "bearing {name} = magnetic(rotor @ {at}, ground @ {stator}, axis = {axis}) {{\n  \
             sensor = 3.33e4, controller = pid, amplifier = 4, ki = 133, kx = 8.9e5\n}}\n"
        ));
    }
    for (name, ..) in bearings {
        text.push_str(&format!("output {name}_gap = gap({name})\n"));
    }
    text.push_str("output wheel_z = position(wheel).z\n");
    text
}
