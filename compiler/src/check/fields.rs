//! The fields of every item kind, one row per field: name, accepted types, variability,
//! whether required, unit and meaning. The checker reads them for each item's block
//! (`check::items`), the language reference's test checks that it documents each, and the
//! messages quote their meanings; the element kinds that follow `joint`, `bearing` and `mount`.

use mbd_dsl::ast::ItemKind;

use super::value::{Ty, Variability};

use Variability::{Constant, Param as P, Time};

/// One field of an item: its name, the types and variability it accepts, whether it is
/// required, its unit and what it means (the language reference lists the same).
#[derive(Clone, Copy, Debug)]
pub struct FieldSpec {
    /// The field's name.
    pub name: &'static str,
    /// Accepted types (empty: a keyword, such as `law = linear`).
    pub tys: &'static [Ty],
    /// The most variable value it accepts.
    pub var: Variability,
    /// Whether it must be given.
    pub required: bool,
    /// SI unit, or "" for none.
    pub unit: &'static str,
    /// Meaning and default.
    pub doc: &'static str,
}

const fn f(
    name: &'static str,
    tys: &'static [Ty],
    var: Variability,
    required: bool,
    unit: &'static str,
    doc: &'static str,
) -> FieldSpec {
    FieldSpec {
        name,
        tys,
        var,
        required,
        unit,
        doc,
    }
}

pub(super) const S: &[Ty] = &[Ty::Scalar];
pub(super) const V: &[Ty] = &[Ty::Vec3];
pub(super) const TF: &[Ty] = &[Ty::Transfer, Ty::Scalar];

pub(super) const MATERIAL: &[FieldSpec] = &[
    f("E", S, P, true, "Pa", "Young's modulus"),
    f("G", S, P, false, "Pa", "shear modulus (give G or nu)"),
    f(
        "nu",
        S,
        P,
        false,
        "",
        "Poisson's ratio, G = E/(2(1+nu)) (give G or nu)",
    ),
    f("rho", S, P, true, "kg/m^3", "density"),
];
pub(super) const PARAM: &[FieldSpec] = &[f(
    "unit",
    &[Ty::Text],
    Constant,
    false,
    "",
    "the param's unit, shown by the model's description, the generated `Params` and the tools that read them, `\"rpm\"`",
)];
pub(super) const OUTPUT: &[FieldSpec] = &[f(
    "unit",
    &[Ty::Text],
    Constant,
    false,
    "",
    "the output's unit (default: the unit of its expression's outermost call, `gap`: m)",
)];
pub(super) const BODY: &[FieldSpec] = &[
    f("mass", S, P, true, "kg", "mass"),
    f(
        "inertia",
        &[Ty::Mat3],
        P,
        true,
        "kg m^2",
        "inertia tensor about the centre of mass, body frame",
    ),
    f(
        "position",
        V,
        P,
        false,
        "m",
        "initial position of the centre of mass, global frame; default [0, 0, 0]",
    ),
    f(
        "orientation",
        &[Ty::Rotation],
        P,
        false,
        "",
        "initial orientation of the body frame; default identity",
    ),
    f(
        "velocity",
        V,
        P,
        false,
        "m/s",
        "initial velocity, global frame; default [0, 0, 0]",
    ),
    f(
        "angular_velocity",
        V,
        P,
        false,
        "rad/s",
        "initial angular velocity, global frame; default [0, 0, 0]",
    ),
];
pub(super) const FRAME: &[FieldSpec] = &[
    f(
        "origin",
        V,
        Time,
        false,
        "m",
        "position of the frame's origin, global frame, may use t; default [0, 0, 0]",
    ),
    f(
        "orientation",
        &[Ty::Rotation],
        Time,
        false,
        "",
        "orientation, may use t; default identity",
    ),
];
pub(super) const BEAM: &[FieldSpec] = &[
    f(
        "material",
        &[Ty::Material],
        Constant,
        true,
        "",
        "the beam's material",
    ),
    f(
        "diameter",
        S,
        P,
        false,
        "m",
        "outer diameter of a circular section",
    ),
    f(
        "inner_diameter",
        S,
        P,
        false,
        "m",
        "inner diameter of a hollow circular section; default 0",
    ),
    f(
        "area",
        S,
        P,
        false,
        "m^2",
        "cross-section area (with Iy, Iz, J instead of diameters)",
    ),
    f(
        "Iy",
        S,
        P,
        false,
        "m^4",
        "second moment of area about the section's y axis",
    ),
    f(
        "Iz",
        S,
        P,
        false,
        "m^4",
        "second moment of area about the section's z axis",
    ),
    f("J", S, P, false, "m^4", "torsion constant"),
    f(
        "shear_factor",
        S,
        P,
        false,
        "",
        "Timoshenko shear factor kappa; default Cowper's value for the circular section",
    ),
    f(
        "damping",
        S,
        P,
        false,
        "s",
        "stiffness-proportional Rayleigh damping, C = damping K; default 0",
    ),
];
pub(super) const SHAFT: &[FieldSpec] = &[
    f(
        "material",
        &[Ty::Material],
        Constant,
        true,
        "",
        "the shaft's material",
    ),
    f(
        "start",
        V,
        P,
        false,
        "m",
        "position of node 0, global frame; default [0, 0, 0]",
    ),
    f(
        "axis",
        V,
        P,
        false,
        "",
        "direction of the shaft, global frame; default [1, 0, 0]",
    ),
    f(
        "damping",
        S,
        P,
        false,
        "s",
        "Rayleigh damping of every element, C = damping K; default 0",
    ),
    f(
        "spin",
        S,
        P,
        false,
        "rad/s",
        "initial spin about the axis of every node; default 0",
    ),
    f(
        "shear_factor",
        S,
        P,
        false,
        "",
        "Timoshenko shear factor; default Cowper's value",
    ),
];
/// The fields of a shaft's `section { .. }`.
pub const SECTION: &[FieldSpec] = &[
    f("length", S, Constant, true, "m", "length of the section"),
    f("diameter", S, P, true, "m", "outer diameter"),
    f(
        "inner_diameter",
        S,
        P,
        false,
        "m",
        "inner diameter; default 0",
    ),
    f(
        "elements",
        S,
        Constant,
        true,
        "",
        "number of beam elements, a whole number >= 1",
    ),
];
/// The fields of a shaft's `disk NAME @ x { .. }`.
pub const DISK: &[FieldSpec] = &[
    f("mass", S, P, true, "kg", "mass added to the node"),
    f(
        "ip",
        S,
        P,
        false,
        "kg m^2",
        "polar moment of inertia (about the shaft axis); default 0",
    ),
    f(
        "id",
        S,
        P,
        false,
        "kg m^2",
        "diametral moment of inertia; default 0",
    ),
];
pub(super) const BEARING: &[FieldSpec] = &[
    f(
        "sensor",
        TF,
        P,
        false,
        "V/m",
        "sensor transfer function G_s(s); default 1",
    ),
    f(
        "controller",
        TF,
        P,
        false,
        "",
        "controller transfer function G_c(s); default 1",
    ),
    f(
        "amplifier",
        TF,
        P,
        false,
        "A/V",
        "power amplifier transfer function G_p(s); default 1",
    ),
    f(
        "law",
        &[],
        Constant,
        false,
        "",
        "`linear` (Eq. 11) or `nonlinear` (Eq. 10); default: nonlinear when the magnet is given",
    ),
    f(
        "ki",
        S,
        P,
        false,
        "N/A",
        "current stiffness k_i (linear law)",
    ),
    f(
        "kx",
        S,
        P,
        false,
        "N/m",
        "displacement stiffness k_x (linear law)",
    ),
    f(
        "pole_area",
        S,
        P,
        false,
        "m^2",
        "pole cross-section area A (nonlinear law, with turns)",
    ),
    f(
        "turns",
        S,
        P,
        false,
        "",
        "windings per pole N (nonlinear law, with pole_area)",
    ),
    f(
        "mu0_a_n2",
        S,
        P,
        false,
        "N m^2/A^2",
        "the lumped constant mu0 A N^2 (instead of pole_area and turns)",
    ),
    f(
        "bias_current",
        S,
        P,
        false,
        "A",
        "bias current I_0 (nonlinear law)",
    ),
    f(
        "static_current",
        S,
        P,
        false,
        "A",
        "static offset current i_0; default 0",
    ),
    f(
        "air_gap",
        S,
        P,
        false,
        "m",
        "nominal air gap delta_0 (nonlinear law)",
    ),
    f(
        "clearance",
        S,
        P,
        false,
        "m",
        "touchdown clearance, for reports; must be less than the air gap",
    ),
    f(
        "power_loss",
        S,
        P,
        false,
        "s",
        "the time the amplifier loses its power: from then its coil currents, held at their values then, decay as exp(-(t - power_loss)/coil_time_constant) and the controller's commands are lost; default never",
    ),
    f(
        "coil_time_constant",
        S,
        P,
        false,
        "s",
        "the time constant tau of the coil currents' decay after the power loss, >= 0; default 0 (they fall to zero at once)",
    ),
    f(
        "max_current",
        S,
        P,
        false,
        "A",
        "the amplifier's current limit I_max, > 0: each coil's current within [0, I_max] (nonlinear law), the current i0 + i_c within [-I_max, I_max] (linear law); default no limit",
    ),
    f(
        "max_voltage",
        S,
        P,
        false,
        "V",
        "the amplifier's voltage limit V_max, > 0: the coil currents become unknowns, L di/dt = clamp(L w_c (i_cmd - i) + R i, -V_max, V_max) - R i (with coil_inductance and current_bandwidth); default no limit (the coils carry the command at once)",
    ),
    f(
        "coil_inductance",
        S,
        P,
        false,
        "H",
        "the inductance L of each coil (of the one current, linear law), > 0; with max_voltage",
    ),
    f(
        "coil_resistance",
        S,
        P,
        false,
        "Ohm",
        "the resistance R of each coil, >= 0; default 0; with max_voltage",
    ),
    f(
        "current_bandwidth",
        S,
        P,
        false,
        "rad/s",
        "the current loop's bandwidth w_c, > 0: below the voltage limit each coil's current follows its command as 1/(1 + s/w_c); with max_voltage",
    ),
    f(
        "sensor_failure",
        S,
        P,
        false,
        "s",
        "the time the sensor's signal is lost: from then the controller's input is zero; default never",
    ),
];
pub(super) const MOUNT: &[FieldSpec] = &[
    f(
        "stiffness",
        V,
        P,
        true,
        "N/m",
        "translational stiffness along the second marker's x, y, z",
    ),
    f(
        "damping",
        V,
        P,
        false,
        "N s/m",
        "translational damping; default [0, 0, 0]",
    ),
    f(
        "rot_stiffness",
        V,
        P,
        false,
        "N m/rad",
        "rotational stiffness; default [0, 0, 0]",
    ),
    f(
        "rot_damping",
        V,
        P,
        false,
        "N m s/rad",
        "rotational damping; default [0, 0, 0]",
    ),
];
pub(super) const TOUCHDOWN: &[FieldSpec] = &[
    f(
        "clearance",
        S,
        P,
        true,
        "m",
        "clearance c between the rotor and the bearing at rest, > 0",
    ),
    f(
        "stiffness",
        S,
        P,
        true,
        "N/m^n",
        "contact stiffness k of the normal law k delta^n, > 0",
    ),
    f(
        "exponent",
        S,
        P,
        false,
        "",
        "exponent n of the normal law, >= 1: 1.5 for Hertzian point contact (the default), 1 for a linear law",
    ),
    f(
        "restitution",
        S,
        Constant,
        false,
        "",
        "coefficient of restitution e in (0, 1] of an impact at `impact_speed`, which fixes the Hunt-Crossley damping; default 1 (no damping)",
    ),
    f(
        "impact_speed",
        S,
        P,
        false,
        "m/s",
        "the normal approach speed at which an impact rebounds with `restitution`, > 0 (required with restitution < 1)",
    ),
    f(
        "friction",
        S,
        P,
        false,
        "",
        "Coulomb friction coefficient mu, >= 0; default 0 (annular and axial only)",
    ),
    f(
        "slip_speed",
        S,
        P,
        false,
        "m/s",
        "the friction's regularisation v_eps: mu F_n v/sqrt(v^2 + v_eps^2), > 0; default 1e-3",
    ),
    f(
        "radius",
        S,
        P,
        false,
        "m",
        "the rotor's contact radius (annular: the journal's; axial: the thrust face's mean), > 0; required with friction",
    ),
    f(
        "race_inertia",
        S,
        P,
        false,
        "kg m^2",
        "the polar moment of inertia of the bearing's race, which then spins freely, > 0; default: no race (the contact is against the stator)",
    ),
    f(
        "race_drag",
        S,
        P,
        false,
        "N m s/rad",
        "viscous drag of the race's spin, >= 0; default 0",
    ),
];
/// A signal's fields; which kind takes each is in [`SIGNAL_KINDS`].
pub(super) const SIGNAL: &[FieldSpec] = &[
    f(
        "amplitude",
        S,
        P,
        false,
        "",
        "harmonic: the amplitude A of A sin(2 pi f t + phase), in the unit of what the signal drives; required",
    ),
    f(
        "frequency",
        S,
        P,
        false,
        "Hz",
        "harmonic: the frequency f, >= 0; required",
    ),
    f(
        "phase",
        S,
        P,
        false,
        "rad",
        "harmonic: the phase at t = 0; default 0",
    ),
    f(
        "significant_amplitude",
        S,
        P,
        false,
        "",
        "jonswap: the significant amplitude a_s = 2 sigma of the motion (its spectrum's area is (a_s/2)^2; a wave's significant height is twice it), >= 0; required",
    ),
    f(
        "peak_period",
        S,
        P,
        false,
        "s",
        "jonswap: the spectrum's peak period T_p, > 0; required",
    ),
    f(
        "gamma",
        S,
        P,
        false,
        "",
        "jonswap: the peak enhancement factor, >= 1 (1: Pierson-Moskowitz); default 3.3",
    ),
    f(
        "seed",
        S,
        P,
        false,
        "",
        "jonswap: the seed of the random frequencies and phases, a whole number >= 0; default 1",
    ),
    f(
        "components",
        S,
        P,
        false,
        "",
        "jonswap: the number of harmonics, a whole number from 1 to 100000; default 200",
    ),
    f(
        "band_low",
        S,
        P,
        false,
        "",
        "jonswap: the lowest frequency as a multiple of the peak's, > 0; default 0.5",
    ),
    f(
        "band_high",
        S,
        P,
        false,
        "",
        "jonswap: the highest frequency as a multiple of the peak's, > `band_low`; default 3",
    ),
    f(
        "file",
        &[Ty::Text],
        Constant,
        false,
        "",
        "record: the CSV file, relative to the model's, with a header naming its columns, the first `t` (s, increasing); required",
    ),
    f(
        "column",
        &[Ty::Text],
        Constant,
        false,
        "",
        "record: the column to play; required",
    ),
    f(
        "offset",
        S,
        P,
        false,
        "s",
        "record: the record's time at t = 0 (a window of a long record); default 0",
    ),
];

/// Each kind of signal, the fields it takes and the ones it requires.
pub const SIGNAL_KINDS: &[(&str, &[&str], &[&str])] = &[
    (
        "harmonic",
        &["amplitude", "frequency", "phase"],
        &["amplitude", "frequency"],
    ),
    (
        "jonswap",
        &[
            "significant_amplitude",
            "peak_period",
            "gamma",
            "seed",
            "components",
            "band_low",
            "band_high",
        ],
        &["significant_amplitude", "peak_period"],
    ),
    ("record", &["file", "column", "offset"], &["file", "column"]),
];

pub(super) const UNBALANCE: &[FieldSpec] = &[
    f("amount", S, P, true, "kg m", "unbalance m e"),
    f(
        "phase",
        S,
        P,
        false,
        "rad",
        "angle of the unbalance about the spin axis at t = 0; default 0",
    ),
    f(
        "axis",
        V,
        P,
        false,
        "",
        "spin axis in the body frame; default the shaft axis for shaft nodes",
    ),
];

/// The fields of an item kind's block (empty for kinds without a block).
pub fn fields_of(kind: ItemKind) -> &'static [FieldSpec] {
    match kind {
        ItemKind::Param => PARAM,
        ItemKind::Output => OUTPUT,
        ItemKind::Material => MATERIAL,
        ItemKind::Body => BODY,
        ItemKind::Frame => FRAME,
        ItemKind::Beam => BEAM,
        ItemKind::Shaft => SHAFT,
        ItemKind::Bearing => BEARING,
        ItemKind::Mount => MOUNT,
        ItemKind::Touchdown => TOUCHDOWN,
        ItemKind::Signal => SIGNAL,
        ItemKind::Unbalance => UNBALANCE,
        _ => &[],
    }
}

/// The element kinds that follow `joint NAME =`, `bearing NAME =`, `mount NAME =` and
/// `touchdown NAME =`.
pub const ELEMENT_KINDS: &[(ItemKind, &str)] = &[
    (ItemKind::Joint, "fixed"),
    (ItemKind::Joint, "revolute"),
    (ItemKind::Joint, "prismatic"),
    (ItemKind::Joint, "spherical"),
    (ItemKind::Bearing, "magnetic"),
    (ItemKind::Mount, "bushing"),
    (ItemKind::Touchdown, "annular"),
    (ItemKind::Touchdown, "radial"),
    (ItemKind::Touchdown, "axial"),
];
