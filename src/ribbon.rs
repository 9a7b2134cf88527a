//! The ribbon: geometry, material and the section stiffnesses derived from them.
//!
//! A flat ribbon of width `w`, thickness `h`, Young modulus `E`, Poisson ratio `nu` and
//! density `rho`, bent into a semicircle of radius `R` (length `L = pi R`). The Kirchhoff
//! stiffnesses follow the paper (Sano & Wada) and `docs/conventions.md`:
//!
//! - `A1 = E h w³ / 12`: bending about `d1`, in the ribbon's own plane (stiff),
//! - `A2 = E h³ w / 12`: bending about `d2`, out of the ribbon's plane (easy),
//! - `C = E h³ w / (6 (1 + nu))`: twist, so that `Gamma = A2 / C = (1 + nu) / 2`.
//!
//! ## References
//! - T. G. Sano and H. Wada, "Twist-induced snapping in a bent elastic ribbon", PRL (2019).

use crate::Real;
use thiserror::Error;

/// A value of the ribbon or model that lies outside its allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{name} = {value}: must be {range}")]
pub struct RangeError {
    /// The ROS parameter name of the offending field.
    pub name: &'static str,
    /// The value that was given.
    pub value: String,
    /// The allowed range, in words.
    pub range: &'static str,
}

/// Geometry and material of the ribbon (all SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ribbon {
    /// Width `w` (m).
    pub width: Real,
    /// Thickness `h` (m).
    pub thickness: Real,
    /// Radius `R` of the semicircular arch between the clamps (m); the length is `pi R`.
    pub arch_radius: Real,
    /// Young modulus `E` (Pa).
    pub young_modulus: Real,
    /// Poisson ratio `nu`, in (-1, 0.5].
    pub poisson_ratio: Real,
    /// Mass density `rho` (kg/m³).
    pub density: Real,
}

impl Ribbon {
    /// The paper's narrow steel ribbon: (h, w, R) = (0.2, 8, 108) mm, E = 200 GPa, nu = 0.3,
    /// rho = 7900 kg/m³.
    pub fn narrow_steel() -> Self {
        Self {
            width: 8e-3,
            thickness: 0.2e-3,
            arch_radius: 0.108,
            young_modulus: 200e9,
            poisson_ratio: 0.3,
            density: 7900.0,
        }
    }

    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<(), RangeError> {
        let positive = |name: &'static str, v: Real| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RangeError {
                    name,
                    value: v.to_string(),
                    range: "finite and > 0",
                })
            }
        };
        positive("ribbon.width", self.width)?;
        positive("ribbon.thickness", self.thickness)?;
        positive("ribbon.arch_radius", self.arch_radius)?;
        positive("ribbon.young_modulus", self.young_modulus)?;
        positive("ribbon.density", self.density)?;
        let nu = self.poisson_ratio;
        if !(nu.is_finite() && nu > -1.0 && nu <= 0.5) {
            return Err(RangeError {
                name: "ribbon.poisson_ratio",
                value: nu.to_string(),
                range: "finite and in (-1, 0.5]",
            });
        }
        Ok(())
    }

    /// Arc length `L = pi R` between the clamps (m).
    pub fn length(&self) -> Real {
        std::f64::consts::PI * self.arch_radius
    }

    /// Cross-section area `w h` (m²).
    pub fn area(&self) -> Real {
        self.width * self.thickness
    }

    /// Stiff (in-plane) bending stiffness `A1 = E h w³ / 12` (N m²).
    pub fn a1(&self) -> Real {
        self.young_modulus * self.thickness * self.width.powi(3) / 12.0
    }

    /// Easy (out-of-plane) bending stiffness `A2 = E h³ w / 12` (N m²).
    pub fn a2(&self) -> Real {
        self.young_modulus * self.thickness.powi(3) * self.width / 12.0
    }

    /// Twist stiffness `C = E h³ w / (6 (1 + nu))` (N m²).
    pub fn twist_stiffness(&self) -> Real {
        self.young_modulus * self.thickness.powi(3) * self.width / (6.0 * (1.0 + self.poisson_ratio))
    }

    /// Axial stiffness `E w h` (N).
    pub fn axial_stiffness(&self) -> Real {
        self.young_modulus * self.area()
    }

    /// `Gamma = A2 / C = (1 + nu) / 2`.
    pub fn gamma(&self) -> Real {
        self.a2() / self.twist_stiffness()
    }

    /// Cross-section parameter `eps = w / h - 1`.
    pub fn eps(&self) -> Real {
        self.width / self.thickness - 1.0
    }

    /// Speed of sound `v_s = sqrt(E / rho)` (m/s).
    pub fn sound_speed(&self) -> Real {
        (self.young_modulus / self.density).sqrt()
    }

    /// Bending time `t_b = R² / (h v_s)` (s).
    pub fn bending_time(&self) -> Real {
        self.arch_radius.powi(2) / (self.thickness * self.sound_speed())
    }

    /// The gravito-bending length `l_g = (A2 / (rho g w h))^(1/3) = (E h² / (12 rho g))^(1/3)`
    /// (m), with the rod's `A2`: the definition that places the paper's thresholds
    /// `R/l_g = 1.16` (M-shape) and `1.43` (no flip) where the rod model finds them (docs/results.md,
    /// "Gravity").
    pub fn gravito_bending_length(&self, g: Real) -> Real {
        (self.young_modulus * self.thickness.powi(2) / (12.0 * self.density * g)).cbrt()
    }

    /// The paper's critical width for folding, `w* = 2.3 sqrt(R h)` (m).
    pub fn critical_width(&self) -> Real {
        2.3 * (self.arch_radius * self.thickness).sqrt()
    }
}

/// `R / l_g` of a ribbon under gravity `g` ([`Ribbon::gravito_bending_length`]); its cube
/// is the gravity number `rho g w h R³ / A2`.
pub fn gravity_ratio(r: &Ribbon, g: Real) -> Real {
    r.arch_radius / r.gravito_bending_length(g)
}
