//! The simulation core's configuration: plain data, checked once where it is built (the
//! ROS parameter layer, [`crate::params`], builds it from declared parameters; a program can
//! build it directly). The core (rod, solver, dynamics) reads only these types.

use crate::Real;
use crate::ribbon::Ribbon;
use nalgebra::Vector3;

/// Which ribbon in-plane stretching energy a scene uses (see [`crate::rod::energy`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RibbonStretchForm {
    /// No in-plane stretching term.
    Off,
    /// `E h w⁵ tau⁴ / 1440` per unit length.
    Quartic,
    /// `E (1 - nu) h w⁵ tau⁴ / 1440` per unit length.
    Quartic1MinusNu,
    /// `(A2 / 2) tau⁴ / (zeta⁻² + kappa²)` per unit length.
    Saturating,
}

impl RibbonStretchForm {
    /// The parameter value naming this form.
    pub fn name(self) -> &'static str {
        match self {
            RibbonStretchForm::Off => "off",
            RibbonStretchForm::Quartic => "quartic",
            RibbonStretchForm::Quartic1MinusNu => "quartic-1mnu",
            RibbonStretchForm::Saturating => "saturating",
        }
    }

    /// The form named `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Off, Self::Quartic, Self::Quartic1MinusNu, Self::Saturating]
            .into_iter()
            .find(|f| f.name() == name)
    }
}

/// The easy-axis bending stiffness of the section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BendingStiffness {
    /// `A2 = E h³ w / 12` (the paper's): a narrow strip, free to curve anticlastically.
    Rod,
    /// `D w = E h³ w / (12 (1 - nu²))`: a wide strip whose anticlastic curvature is
    /// suppressed (Searle's parameter `w² / (R h)` large).
    Plate,
}

impl BendingStiffness {
    /// The parameter value naming this choice.
    pub fn name(self) -> &'static str {
        match self {
            BendingStiffness::Rod => "rod",
            BendingStiffness::Plate => "plate",
        }
    }

    /// The stiffness named `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Rod, Self::Plate].into_iter().find(|b| b.name() == name)
    }

    /// `A2 / (E h³ w / 12)`.
    pub fn factor(self, r: &Ribbon) -> Real {
        match self {
            BendingStiffness::Rod => 1.0,
            BendingStiffness::Plate => 1.0 / (1.0 - r.poisson_ratio * r.poisson_ratio),
        }
    }
}

/// Newton solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverParams {
    /// Convergence: the largest component of the last Newton step, relative to `R` for
    /// positions and in rad for twist angles (default: 1e-9). Newton converges
    /// quadratically here, so the error left after that step is far smaller.
    pub tolerance: Real,
    /// Most Newton iterations for one equilibrium (default: 200).
    pub max_iterations: usize,
}

/// Damping of the dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampingParams {
    /// Isotropic drag, force per unit length per unit velocity (N s/m², default 0.1).
    pub drag: Real,
    /// Kelvin–Voigt relaxation time of the strains (s, default 0).
    pub kelvin_voigt: Real,
}

/// Limits of the motorized stages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageParams {
    /// Largest angular speed (rad/s, default pi).
    pub max_speed: Real,
    /// Largest angular acceleration (rad/s², default 20 pi).
    pub max_acceleration: Real,
}

/// Everything the simulation core needs, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Geometry and material.
    pub ribbon: Ribbon,
    /// Number `N` of segments of the arch between the clamp centres.
    pub segments: usize,
    /// Gravitational acceleration in use, lab frame (m/s², default zero): the requested one,
    /// or zero where its share is below [`crate::scene::GRAVITY_MIN_SHARE`].
    pub gravity: Vector3<Real>,
    /// Gravitational acceleration as requested (`model.gravity`).
    pub gravity_requested: Vector3<Real>,
    /// The requested in-plane stretching form; `None` is `auto` (chosen by
    /// [`crate::scene::resolve_ribbon_stretch`]).
    pub ribbon_stretch_choice: Option<RibbonStretchForm>,
    /// The in-plane stretching form in use.
    pub ribbon_stretch: RibbonStretchForm,
    /// The requested bending stiffness; `None` is `auto` (chosen by
    /// [`crate::scene::resolve_bending_stiffness`]).
    pub bending_stiffness_choice: Option<BendingStiffness>,
    /// The bending stiffness in use.
    pub bending_stiffness: BendingStiffness,
    /// Solver settings.
    pub solver: SolverParams,
    /// Damping.
    pub damping: DampingParams,
    /// Stage limits.
    pub stage: StageParams,
    /// How the simulation integrates (`dynamics.integrator`).
    pub integrator: Method,
    /// The longest (adaptive) or fixed time step of the implicit integrators (s).
    pub dt: Real,
    /// Adaptive, error-controlled steps.
    pub adaptive: bool,
    /// Local error allowed per adaptive step (relative to R, rad).
    pub tolerance: Real,
}

impl Default for SimConfig {
    /// The paper's narrow steel ribbon (8 x 0.2 mm, R = 108 mm) at N = 50, every `auto` rule
    /// applied ([`crate::scene::resolve`]): the declared parameters' defaults
    /// (`crate::params`; a test holds the two equal).
    fn default() -> Self {
        let mut cfg = Self {
            ribbon: Ribbon::narrow_steel(),
            segments: 50,
            gravity: Vector3::zeros(),
            gravity_requested: Vector3::zeros(),
            ribbon_stretch_choice: None,
            ribbon_stretch: RibbonStretchForm::Off,
            bending_stiffness_choice: None,
            bending_stiffness: BendingStiffness::Rod,
            solver: SolverParams {
                tolerance: 1e-9,
                max_iterations: 200,
            },
            damping: DampingParams {
                drag: 0.1,
                kelvin_voigt: 0.0,
            },
            // Half a turn a second, reached in 50 ms.
            stage: StageParams {
                max_speed: std::f64::consts::PI,
                max_acceleration: 20.0 * std::f64::consts::PI,
            },
            integrator: Method::Hybrid,
            dt: 2e-3,
            adaptive: true,
            tolerance: 1e-4,
        };
        crate::scene::resolve(&mut cfg);
        cfg
    }
}

impl SimConfig {
    /// This configuration for `ribbon`, the `auto` rules applied anew.
    pub fn with_ribbon(mut self, ribbon: Ribbon) -> Self {
        self.ribbon = ribbon;
        crate::scene::resolve(&mut self);
        self
    }

    /// This configuration with gravity `g` requested (m/s², lab frame), the `auto` rules
    /// applied anew.
    pub fn with_gravity(mut self, g: Vector3<Real>) -> Self {
        self.gravity_requested = g;
        crate::scene::resolve(&mut self);
        self
    }

    /// This configuration with the in-plane stretching `choice` (`None`: `auto`), resolved.
    pub fn with_ribbon_stretch(mut self, choice: Option<RibbonStretchForm>) -> Self {
        self.ribbon_stretch_choice = choice;
        crate::scene::resolve(&mut self);
        self
    }

    /// This configuration with the bending stiffness `choice` (`None`: `auto`), resolved.
    pub fn with_bending_stiffness(mut self, choice: Option<BendingStiffness>) -> Self {
        self.bending_stiffness_choice = choice;
        crate::scene::resolve(&mut self);
        self
    }
}

/// A time integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Backward Euler.
    ImplicitEuler,
    /// Second-order backward differences.
    Bdf2,
    /// Newmark average acceleration (trapezoidal).
    Newmark,
    /// Symplectic (semi-implicit) Euler, explicit.
    Symplectic,
}

impl Integrator {
    /// Parses a `dynamics.integrator` value other than `hybrid`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "implicit-euler" => Some(Self::ImplicitEuler),
            "bdf2" => Some(Self::Bdf2),
            "newmark" => Some(Self::Newmark),
            "symplectic" => Some(Self::Symplectic),
            _ => None,
        }
    }

    /// The parameter value naming this integrator.
    pub fn name(self) -> &'static str {
        match self {
            Self::ImplicitEuler => "implicit-euler",
            Self::Bdf2 => "bdf2",
            Self::Newmark => "newmark",
            Self::Symplectic => "symplectic",
        }
    }
}

/// How the simulation integrates: the hybrid (quasi-static tracking, time integration by
/// BDF2 through snaps and fast stage motion) or one time integrator throughout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Quasi-static tracking with BDF2 dynamics where needed (`hybrid`).
    Hybrid,
    /// One integrator throughout.
    Integrator(Integrator),
}

impl Method {
    /// Every `dynamics.integrator` value, each parsed by [`Method::from_name`].
    pub const NAMES: [&'static str; 5] = ["implicit-euler", "bdf2", "newmark", "symplectic", "hybrid"];

    /// Parses a `dynamics.integrator` value.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "hybrid" => Some(Self::Hybrid),
            _ => Integrator::from_name(name).map(Self::Integrator),
        }
    }

    /// The parameter value naming this method.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hybrid => "hybrid",
            Self::Integrator(i) => i.name(),
        }
    }

    /// Whether this is the explicit integrator (bound by its stability limit).
    pub fn is_explicit(self) -> bool {
        self == Self::Integrator(Integrator::Symplectic)
    }
}

impl std::str::FromStr for Method {
    type Err = String;

    fn from_str(name: &str) -> Result<Self, String> {
        Self::from_name(name).ok_or_else(|| format!("unknown integrator `{name}`: one of {}", Self::NAMES.join(", ")))
    }
}
