//! The core's configuration from the parameters: every value read with its declared type,
//! the `auto` rules applied by [`crate::scene::resolve`].

use super::{ConfigError, ParamMap};
use crate::config::{DampingParams, RibbonStretchForm, SimConfig, SolverParams, StageParams};
use crate::ribbon::Ribbon;
use nalgebra::Vector3;

impl SimConfig {
    /// Builds and validates a configuration from raw values.
    pub fn from_params(p: &ParamMap) -> Result<Self, ConfigError> {
        let ribbon = Ribbon {
            width: p.double("ribbon.width")?,
            thickness: p.double("ribbon.thickness")?,
            arch_radius: p.double("ribbon.arch_radius")?,
            young_modulus: p.double("ribbon.young_modulus")?,
            poisson_ratio: p.double("ribbon.poisson_ratio")?,
            density: p.double("ribbon.density")?,
        };
        let mut cfg = Self {
            ribbon,
            segments: p.integer("model.segments")? as usize,
            gravity: Vector3::zeros(),
            gravity_requested: p.vector3("model.gravity")?,
            ribbon_stretch: RibbonStretchForm::Off,
            // A checked choice: `auto` or one of the names.
            ribbon_stretch_choice: RibbonStretchForm::from_name(p.choice("model.ribbon_stretch")?),
            bending_stiffness: crate::config::BendingStiffness::Rod,
            bending_stiffness_choice: crate::config::BendingStiffness::from_name(p.choice("model.bending_stiffness")?),
            solver: SolverParams {
                tolerance: p.double("solver.tolerance")?,
                max_iterations: p.integer("solver.max_iterations")? as usize,
            },
            damping: DampingParams {
                drag: p.double("damping.drag")?,
                kelvin_voigt: p.double("damping.kelvin_voigt")?,
            },
            stage: StageParams {
                max_speed: p.double("stage.max_speed")?,
                max_acceleration: p.double("stage.max_acceleration")?,
            },
            // The choice was checked against INTEGRATORS, which is Method::NAMES.
            integrator: p
                .choice("dynamics.integrator")?
                .parse()
                .expect("every name in INTEGRATORS is a Method"),
            dt: p.double("dynamics.dt")?,
            adaptive: p.boolean("dynamics.adaptive")?,
            tolerance: p.double("dynamics.tolerance")?,
        };
        crate::scene::resolve(&mut cfg);
        Ok(cfg)
    }

    /// The defaults of [`super::PARAMETERS`].
    pub fn default_config() -> Self {
        Self::from_params(&ParamMap::defaults()).expect("defaults are valid")
    }
}
