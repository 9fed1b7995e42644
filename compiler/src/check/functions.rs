//! The functions of the language, one row each: the checker reads them for calls and their
//! messages, the description for the units of outputs, the language reference's test for its
//! list.

/// A function of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Function {
    /// Its name.
    pub name: &'static str,
    /// Its signature, for messages.
    pub signature: &'static str,
    /// What it returns.
    pub returns: &'static str,
    /// The unit of what it returns, when the function fixes it (empty otherwise).
    pub unit: &'static str,
}

/// Every function of the language.
pub const FUNCTIONS: &[Function] = &[
    Function {
        name: "sin",
        signature: "sin(x)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "cos",
        signature: "cos(x)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "tan",
        signature: "tan(x)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "exp",
        signature: "exp(x)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "log",
        signature: "log(x)",
        returns: "scalar, natural logarithm, x > 0",
        unit: "",
    },
    Function {
        name: "sqrt",
        signature: "sqrt(x)",
        returns: "scalar, x >= 0",
        unit: "",
    },
    Function {
        name: "abs",
        signature: "abs(x)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "step",
        signature: "step(x)",
        returns: "scalar: 1 where x >= 0, else 0 (switches loads on and off in time)",
        unit: "",
    },
    Function {
        name: "atan2",
        signature: "atan2(y, x)",
        returns: "scalar, the angle of (x, y)",
        unit: "",
    },
    Function {
        name: "min",
        signature: "min(a, b)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "max",
        signature: "max(a, b)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "norm",
        signature: "norm(v)",
        returns: "scalar, Euclidean length of a vector",
        unit: "",
    },
    Function {
        name: "dot",
        signature: "dot(u, v)",
        returns: "scalar",
        unit: "",
    },
    Function {
        name: "cross",
        signature: "cross(u, v)",
        returns: "vector",
        unit: "",
    },
    Function {
        name: "diag",
        signature: "diag(a, b, c)",
        returns: "3x3 matrix",
        unit: "",
    },
    Function {
        name: "rot_x",
        signature: "rot_x(angle)",
        returns: "rotation about x",
        unit: "",
    },
    Function {
        name: "rot_y",
        signature: "rot_y(angle)",
        returns: "rotation about y",
        unit: "",
    },
    Function {
        name: "rot_z",
        signature: "rot_z(angle)",
        returns: "rotation about z",
        unit: "",
    },
    Function {
        name: "axis_angle",
        signature: "axis_angle(axis, angle)",
        returns: "rotation about a vector",
        unit: "",
    },
    Function {
        name: "position",
        signature: "position(marker)",
        returns: "vector, global position of a marker",
        unit: "m",
    },
    Function {
        name: "velocity",
        signature: "velocity(marker)",
        returns: "vector, global velocity of a marker",
        unit: "m/s",
    },
    Function {
        name: "angular_velocity",
        signature: "angular_velocity(body)",
        returns: "vector, global angular velocity",
        unit: "rad/s",
    },
    Function {
        name: "rel_position",
        signature: "rel_position(m1, m2, in = frame)",
        returns: "vector, m1 relative to m2 in a frame's axes",
        unit: "m",
    },
    Function {
        name: "gap",
        signature: "gap(bearing)",
        returns: "scalar, rotor displacement the bearing's sensor sees, m",
        unit: "m",
    },
    Function {
        name: "current",
        signature: "current(bearing)",
        returns: "scalar, control current, A",
        unit: "A",
    },
    Function {
        name: "force",
        signature: "force(bearing)",
        returns: "scalar, bearing force on the rotor along its axis, N",
        unit: "N",
    },
    Function {
        name: "spin",
        signature: "spin(body)",
        returns: "scalar, angular velocity about the body's x axis, rad/s",
        unit: "rad/s",
    },
];
