//! `ribbon-actuator`: a simulated twist-actuated snapping ribbon.
//!
//! An elastic ribbon is bent into a semicircular arch between two rotary stages; turning the
//! stages twists it until a narrow ribbon snaps inside out (Sano & Wada). This crate is the
//! simulation core: a discrete elastic rod of the clamped arch, static equilibrium tracking
//! with stability, the snap, and the linear theory it is checked against; the middleware
//! lives at its edge, in `ros` and `stream` (feature `middleware`).
//!
//! Conventions (frames, stage angles, signs) are those of `docs/conventions.md`: lab `x`
//! from the left clamp to the right one, `z` to the apex; stage angles `phi_left`,
//! `phi_right` in rad; stage torque `tau_i = dE/dphi_i`.
//!
//! # Layout
//! - [`ribbon`]: geometry, material, stiffnesses and scales.
//! - [`config`]: the core's configuration, plain data.
//! - [`params`]: the declared parameters, ROS 2 parameter files, validation: builds a
//!   [`config::SimConfig`].
//! - [`scene`]: which energy terms a scene needs, and the `auto` rules that choose them.
//! - [`rod`]: the discrete elastic rod: discretization, frames, strains, energy terms.
//! - [`linalg`]: banded symmetric matrices and their `L D Lᵀ` factorization.
//! - [`solver`]: Newton equilibrium, stability, continuation in the stage angles, the snap.
//! - [`observe`]: observables of a state (centerline, `y0`, torques, wrenches, ...).
//! - [`actuator`]: the virtual actuator a controller drives: the hybrid simulation one
//!   control period at a time, with the distance to the next snap.
//! - [`dynamics`]: time integrators, damping, the stages, the hybrid simulation and snap
//!   events.
//! - [`background`]: the threads that work beside a control loop (the scout, the landing)
//!   and their scheduling priority.
//! - [`parallel`]: independent work (the map's rays, the phase diagrams' sweeps, the
//!   pareto study's runs) on every core, in order whatever the thread count.
//! - [`study`]: the speed-against-accuracy study of the integrators.
//! - [`phase`]: the paper's phase diagrams (flip against fold, phi* against eps, gravity).
//! - [`theory`]: the linearized Kirchhoff theory of the arch and the paper's closed forms.
//! - `ros`: the ROS 2 node over ros2-client (the middleware edge; feature `middleware`, on
//!   by default).
//! - `stream`: the zero-copy state stream over iceoryx2 (the node's other edge; feature
//!   `middleware`).

// Numerical kernels index several arrays with one loop variable; iterators would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod actuator;
pub mod background;
pub mod config;
pub mod dynamics;
pub mod linalg;
pub mod observe;
pub mod parallel;
pub mod params;
pub mod phase;
pub mod picture;
pub mod ribbon;
pub mod rod;
#[cfg(feature = "middleware")]
pub mod ros;
pub mod scene;
mod scratch;
pub mod solver;
#[cfg(feature = "middleware")]
pub mod stream;
pub mod study;
pub mod theory;

/// The scalar type of the simulation.
pub type Real = f64;
