//! The declared parameters: each name with its type, range, default and a line of doc. A
//! name not in [`PARAMETERS`] is refused wherever it comes from.

use crate::config::Method;

/// The declared type and allowed range of a parameter.
#[derive(Debug, Clone, Copy)]
pub enum ParamKind {
    /// A finite double; `range` says in words which values are allowed, `check` decides.
    Double {
        /// Allowed values, in words.
        range: &'static str,
        /// Accepts the allowed values.
        check: fn(f64) -> bool,
    },
    /// An integer with a lower bound.
    Integer {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// Three finite doubles.
    Vector3,
    /// `true` or `false`.
    Bool,
    /// One of a fixed list of strings.
    Choice(&'static [&'static str]),
    /// A free string; `range` says in words which values are allowed, `check` decides.
    Text {
        /// Allowed values, in words.
        range: &'static str,
        /// Accepts the allowed values.
        check: fn(&str) -> bool,
    },
}

/// One declared parameter.
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    /// ROS dotted name.
    pub name: &'static str,
    /// Type and range.
    pub kind: ParamKind,
    /// Default value, as a YAML scalar or flow sequence.
    pub default: &'static str,
    /// One line for humans, with the unit.
    pub doc: &'static str,
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

fn poisson(x: f64) -> bool {
    x.is_finite() && x > -1.0 && x <= 0.5
}

/// `record.path`: empty (off) or a file name; no NUL (no file system takes it).
fn record_path(s: &str) -> bool {
    !s.contains('\0')
}

/// `record.flush_period`: from 10 ms (a flush writes a chunk and asks the disk to keep it)
/// to a minute.
fn flush_period(x: f64) -> bool {
    x.is_finite() && (0.01..=60.0).contains(&x)
}

/// `clock.lead`: from 0 (off) to a second ahead of the wall clock (a copy of the simulation,
/// 0.16 MB at N = 50, is kept before about every second period ahead: a second is some
/// 80 MB; `REPLAY_WORK` in the node).
fn lead(x: f64) -> bool {
    x.is_finite() && (0.0..=1.0).contains(&x)
}

fn frame_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
}

/// `dynamics.tolerance`: at most 0.1 (a tenth of R per step says nothing), at least 1e-10
/// (below it the error estimate sinks under the implicit Newton's own 1e-13 and the steps
/// under 1e-7 of `dt`, so a step would never be accepted in useful time).
fn tolerance(x: f64) -> bool {
    x.is_finite() && (1e-10..=0.1).contains(&x)
}

/// `dynamics.dt`: at least 1e-8 s (a control period of 1 ms is then 1e5 fixed steps: slow
/// but bounded; the explicit integrator's limit at N = 50 is 1.4e-6 s), at most 1 s.
fn time_step(x: f64) -> bool {
    x.is_finite() && (1e-8..=1.0).contains(&x)
}

fn rate(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x <= 1000.0
}

/// The names of the node's clock modes.
pub const CLOCK_MODES: &[&str] = &["realtime", "fast"];

/// The names of the time integrators (see [`crate::dynamics`]).
pub const INTEGRATORS: &[&str] = &Method::NAMES;

/// The names of the section's bending stiffness choices (see [`crate::config::BendingStiffness`]).
pub const BENDING_STIFFNESSES: &[&str] = &["rod", "plate", "auto"];

/// The names of the ribbon in-plane stretching forms (see [`crate::rod::energy`]).
pub const RIBBON_STRETCH_FORMS: &[&str] = &["off", "quartic", "quartic-1mnu", "saturating", "auto"];

/// Every parameter the simulation core reads.
pub const PARAMETERS: &[ParamSpec] = &[
    ParamSpec {
        name: "ribbon.width",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "0.008",
        doc: "ribbon width w (m)",
    },
    ParamSpec {
        name: "ribbon.thickness",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "0.0002",
        doc: "ribbon thickness h (m)",
    },
    ParamSpec {
        name: "ribbon.arch_radius",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "0.108",
        doc: "radius R of the semicircular arch; the ribbon length is pi R (m)",
    },
    ParamSpec {
        name: "ribbon.young_modulus",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "200.0e9",
        doc: "Young modulus E (Pa)",
    },
    ParamSpec {
        name: "ribbon.poisson_ratio",
        kind: ParamKind::Double {
            range: "finite and in (-1, 0.5]",
            check: poisson,
        },
        default: "0.3",
        doc: "Poisson ratio nu (1)",
    },
    ParamSpec {
        name: "ribbon.density",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "7900.0",
        doc: "mass density rho (kg/m^3)",
    },
    ParamSpec {
        name: "model.segments",
        kind: ParamKind::Integer { min: 4, max: 100_000 },
        default: "50",
        doc: "number N of rod segments of the arch between the clamp centres (1)",
    },
    ParamSpec {
        name: "model.gravity",
        kind: ParamKind::Vector3,
        default: "[0.0, 0.0, 0.0]",
        doc: "gravitational acceleration in the lab frame (m/s^2)",
    },
    ParamSpec {
        name: "model.ribbon_stretch",
        kind: ParamKind::Choice(RIBBON_STRETCH_FORMS),
        default: "auto",
        doc: "ribbon in-plane stretching term: off | quartic | quartic-1mnu | saturating | auto",
    },
    ParamSpec {
        name: "model.bending_stiffness",
        kind: ParamKind::Choice(BENDING_STIFFNESSES),
        default: "auto",
        doc: "easy-axis bending stiffness: rod (E h^3 w / 12) | plate (E h^3 w / (12 (1 - nu^2))) | auto (plate where w^2/(R h) > 10 and nu > 0.21, see docs/model.md)",
    },
    ParamSpec {
        name: "damping.drag",
        kind: ParamKind::Double {
            range: "finite and >= 0",
            check: non_negative,
        },
        default: "0.1",
        doc: "isotropic drag: force per unit length per velocity (N s/m^2)",
    },
    ParamSpec {
        name: "damping.kelvin_voigt",
        kind: ParamKind::Double {
            range: "finite and >= 0",
            check: non_negative,
        },
        default: "0.0",
        doc: "Kelvin-Voigt internal viscosity: relaxation time of the strains (s)",
    },
    ParamSpec {
        name: "stage.max_speed",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "3.141592653589793",
        doc: "largest angular speed of a stage (rad/s)",
    },
    ParamSpec {
        name: "stage.max_acceleration",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "62.83185307179586",
        doc: "largest angular acceleration of a stage (rad/s^2)",
    },
    ParamSpec {
        name: "dynamics.integrator",
        kind: ParamKind::Choice(INTEGRATORS),
        default: "hybrid",
        doc: "time integration: implicit-euler | bdf2 | newmark | symplectic | hybrid",
    },
    ParamSpec {
        name: "dynamics.dt",
        kind: ParamKind::Double {
            range: "finite and in [1e-8, 1]",
            check: time_step,
        },
        default: "2.0e-3",
        doc: "the longest time step of the implicit integrators with dynamics.adaptive, else their fixed step (s); symplectic needs dt below its stability limit, about the axial wave's crossing time of a segment",
    },
    ParamSpec {
        name: "dynamics.adaptive",
        kind: ParamKind::Bool,
        default: "true",
        doc: "adaptive, error-controlled steps of the implicit integrators (at most dynamics.dt); false: fixed steps of dynamics.dt",
    },
    ParamSpec {
        name: "dynamics.tolerance",
        kind: ParamKind::Double {
            range: "finite and in [1e-10, 0.1]",
            check: tolerance,
        },
        default: "1.0e-4",
        doc: "local error allowed per adaptive step: the largest error of a node position relative to R, or of a twist in rad",
    },
    ParamSpec {
        name: "clock.mode",
        kind: ParamKind::Choice(CLOCK_MODES),
        default: "realtime",
        doc: "node clock: realtime (paced to the wall clock) | fast (as fast as it goes, publishing /clock)",
    },
    ParamSpec {
        name: "clock.lead",
        kind: ParamKind::Double {
            range: "in [0, 1]",
            check: lead,
        },
        default: "0.25",
        doc: "node, realtime: how far ahead of the wall clock (s) the simulation may run while the ribbon moves, each period published at its time and taken back when a command, a reset or new parameters come first; 0: off; read at start-up",
    },
    ParamSpec {
        name: "frame_id",
        kind: ParamKind::Text {
            range: "a non-empty frame name ([A-Za-z0-9_/])",
            check: frame_name,
        },
        default: "ribbon_base",
        doc: "frame of the centerline poses and the wrenches",
    },
    ParamSpec {
        name: "record.path",
        kind: ParamKind::Text {
            range: "empty (off) or a file name",
            check: record_path,
        },
        default: "''",
        doc: "node: record what it receives and publishes to this MCAP file (rosbag2-compatible), for `ribbon-sim replay`; empty: off; read at start-up",
    },
    ParamSpec {
        name: "record.flush_period",
        kind: ParamKind::Double {
            range: "in [0.01, 60]",
            check: flush_period,
        },
        default: "1.0",
        doc: "node: wall time (s) between two flushes of the recording to disk, each a complete file (docs/RELIABILITY.md): what a crash can lose; read at start-up",
    },
    ParamSpec {
        name: "iceoryx2.enabled",
        kind: ParamKind::Bool,
        default: "true",
        doc: "node: publish the full state every simulation step, zero-copy, on the iceoryx2 service <node>/state",
    },
    ParamSpec {
        name: "rate.joint_states",
        kind: ParamKind::Double {
            range: "finite and in (0, 1000]",
            check: rate,
        },
        default: "100.0",
        doc: "publishing rate of joint_states (Hz)",
    },
    ParamSpec {
        name: "rate.state",
        kind: ParamKind::Double {
            range: "finite and in (0, 1000]",
            check: rate,
        },
        default: "100.0",
        doc: "publishing rate of state and the stage wrenches (Hz)",
    },
    ParamSpec {
        name: "rate.centerline",
        kind: ParamKind::Double {
            range: "finite and in (0, 1000]",
            check: rate,
        },
        default: "30.0",
        doc: "publishing rate of centerline (Hz)",
    },
    ParamSpec {
        name: "command.max_angle",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "62.83185307179586",
        doc: "largest accepted |stage setpoint| (rad); beyond it a command is clamped and counted",
    },
    ParamSpec {
        name: "solver.tolerance",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "1.0e-9",
        doc: "Newton convergence: the last step's largest component, relative to R and in rad (1)",
    },
    ParamSpec {
        name: "solver.max_iterations",
        kind: ParamKind::Integer { min: 1, max: 100_000 },
        default: "200",
        doc: "most Newton iterations for one equilibrium (1)",
    },
];

/// Looks a parameter up in [`PARAMETERS`].
pub fn spec(name: &str) -> Option<&'static ParamSpec> {
    PARAMETERS.iter().find(|p| p.name == name)
}
