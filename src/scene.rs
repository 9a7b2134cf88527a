//! As little model as the scene needs: which energy terms a configuration uses, and why.
//!
//! The rod's stretching, bending and twisting are always in. The others are estimated from
//! the scene's scales and included only where they change the answer by more than a stated
//! tolerance:
//! - in-plane stretching of the twisted ribbon (`model.ribbon_stretch = auto`): its share of
//!   the twist energy at twist density `1/R`, `(1 + nu) w⁴ / (120 R² h²)`
//!   ([`ribbon_stretch_share`]), above 1 %;
//! - the plate's bending stiffness (`model.bending_stiffness = auto`): Searle's parameter
//!   `w² / (R h)` above 10 and the factor `1 / (1 - nu²)` above 1.05;
//! - gravity (`model.gravity` non-zero): its share of the bending energy, the gravity
//!   number `rho g w h R³ / A2` ([`gravity_share`]), above [`GRAVITY_MIN_SHARE`].

use crate::Real;
use crate::config::{BendingStiffness, RibbonStretchForm, SimConfig};
use crate::ribbon::Ribbon;

/// Gravity's share below which it is left out (0.1 %: the response then moves by less than
/// that fraction of the bending scale).
pub const GRAVITY_MIN_SHARE: Real = 1e-3;

/// The gravity number `rho g w h R³ / A2` (rod `A2`): weight against bending stiffness. It is
/// `(R / l_g)³` for `l_g = (A2 / (rho g w h))^(1/3) = (E h² / (12 rho g))^(1/3)`.
pub fn gravity_share(r: &crate::ribbon::Ribbon, g: Real) -> Real {
    r.density * g * r.area() * r.arch_radius.powi(3) / r.a2()
}

/// Applies every `auto` rule to `cfg`: the in-plane form and the bending stiffness from
/// their choices, gravity from the requested vector (left out below
/// [`GRAVITY_MIN_SHARE`]), all for `cfg.ribbon`. Call it after changing the ribbon or a
/// choice.
pub fn resolve(cfg: &mut SimConfig) {
    let ribbon = cfg.ribbon;
    cfg.ribbon_stretch = resolve_ribbon_stretch(cfg.ribbon_stretch_choice, &ribbon);
    cfg.bending_stiffness = resolve_bending_stiffness(cfg.bending_stiffness_choice, &ribbon);
    let g = cfg.gravity_requested;
    cfg.gravity = if gravity_share(&ribbon, g.norm()) > GRAVITY_MIN_SHARE {
        g
    } else {
        nalgebra::Vector3::zeros()
    };
}

/// One energy term in use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Term {
    /// Its name (`stretch`, `bend`, `twist`, `ribbon_stretch:<form>`, `bending:plate`,
    /// `gravity`).
    pub name: String,
    /// Why it is in.
    pub reason: String,
}

/// The terms a configuration uses, with the reasons; and, as terms left out, why.
pub fn terms(cfg: &SimConfig) -> (Vec<Term>, Vec<Term>) {
    let r = &cfg.ribbon;
    let term = |name: &str, reason: String| Term {
        name: name.into(),
        reason,
    };
    let mut used = vec![
        term("stretch", "always (a stiff penalty for inextensibility)".into()),
        term("bend", "always".into()),
        term("twist", "always".into()),
    ];
    let mut left_out = Vec::new();
    let share = ribbon_stretch_share(r);
    let how = |choice: Option<&'static str>, auto_reason: String| match choice {
        None => auto_reason,
        Some(name) => format!("requested ({name})"),
    };
    match cfg.ribbon_stretch {
        RibbonStretchForm::Off => left_out.push(term(
            "ribbon_stretch",
            how(
                cfg.ribbon_stretch_choice.map(RibbonStretchForm::name),
                format!(
                    "share (1 + nu) w^4/(120 R^2 h^2) = {:.2} % <= {:.0} %",
                    100.0 * share,
                    100.0 * RIBBON_STRETCH_AUTO_SHARE
                ),
            ),
        )),
        form => used.push(term(
            &format!("ribbon_stretch:{}", form.name()),
            how(
                cfg.ribbon_stretch_choice.map(RibbonStretchForm::name),
                format!(
                    "share (1 + nu) w^4/(120 R^2 h^2) = {:.2} % > {:.0} %",
                    100.0 * share,
                    100.0 * RIBBON_STRETCH_AUTO_SHARE
                ),
            ),
        )),
    }
    let searle = searle_parameter(r);
    let plate_change = BendingStiffness::Plate.factor(r) - 1.0;
    let bending_reason = format!(
        "w^2/(R h) = {searle:.2} (plate above {BENDING_AUTO_SEARLE}), 1/(1 - nu^2) - 1 = {:.1} %",
        100.0 * plate_change
    );
    match cfg.bending_stiffness {
        BendingStiffness::Plate => used.push(term(
            "bending:plate",
            how(cfg.bending_stiffness_choice.map(BendingStiffness::name), bending_reason),
        )),
        BendingStiffness::Rod => left_out.push(term(
            "bending:plate",
            how(cfg.bending_stiffness_choice.map(BendingStiffness::name), bending_reason),
        )),
    }
    let g = cfg.gravity_requested.norm();
    if g > 0.0 {
        let share = gravity_share(r, g);
        let reason = format!(
            "rho g w h R^3/A2 = {share:.3e} (R/l_g = {:.3}) vs {GRAVITY_MIN_SHARE:.0e}",
            crate::ribbon::gravity_ratio(r, g)
        );
        if cfg.gravity.norm() > 0.0 {
            used.push(term("gravity", reason));
        } else {
            left_out.push(term("gravity", reason));
        }
    }
    (used, left_out)
}

/// Share of the in-plane stretching energy in the twist energy at twist density `1/R`,
/// `(1 + nu) w⁴ / (120 R² h²)` (the ratio of `E h w⁵ tau⁴ / 1440` to `C tau² / 2`).
pub fn ribbon_stretch_share(r: &Ribbon) -> Real {
    (1.0 + r.poisson_ratio) * r.width.powi(4) / (120.0 * (r.arch_radius * r.thickness).powi(2))
}

/// Share below which `auto` leaves the in-plane stretching term out.
pub const RIBBON_STRETCH_AUTO_SHARE: Real = 0.01;

/// The form requested, or for `auto` (`None`) the saturating form where
/// [`ribbon_stretch_share`] exceeds [`RIBBON_STRETCH_AUTO_SHARE`], otherwise off.
pub fn resolve_ribbon_stretch(choice: Option<RibbonStretchForm>, r: &Ribbon) -> RibbonStretchForm {
    match choice {
        Some(form) => form,
        None if ribbon_stretch_share(r) > RIBBON_STRETCH_AUTO_SHARE => RibbonStretchForm::Saturating,
        None => RibbonStretchForm::Off,
    }
}

/// Searle's parameter `w² / (R h)`: how far the anticlastic curvature of the bent arch is
/// suppressed (about 1 at the crossover from rod to plate behaviour).
pub fn searle_parameter(r: &Ribbon) -> Real {
    r.width * r.width / (r.arch_radius * r.thickness)
}

/// Searle's parameter above which `auto` takes the plate stiffness: the anticlastic
/// curvature is then confined to edge layers of width ~ sqrt(R h), a third of the width or
/// less, and most of the section bends as a plate.
pub const BENDING_AUTO_SEARLE: Real = 10.0;

/// The smallest change of `A2` that `auto` lets through: below it (`1/(1 - nu²) - 1 < 5 %`,
/// i.e. `|nu| < 0.21`) rod and plate are the same model within the scenes' tolerance.
pub const BENDING_AUTO_CHANGE: Real = 0.05;

/// The stiffness requested, or for `auto` (`None`) the plate's where the section is wide
/// against the arch (`w² / (R h) >` [`BENDING_AUTO_SEARLE`]) and the plate factor changes
/// `A2` by more than [`BENDING_AUTO_CHANGE`]; the rod's otherwise.
pub fn resolve_bending_stiffness(choice: Option<BendingStiffness>, r: &Ribbon) -> BendingStiffness {
    match choice {
        Some(b) => b,
        None if searle_parameter(r) > BENDING_AUTO_SEARLE
            && BendingStiffness::Plate.factor(r) - 1.0 > BENDING_AUTO_CHANGE =>
        {
            BendingStiffness::Plate
        }
        None => BendingStiffness::Rod,
    }
}
