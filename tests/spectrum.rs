//! The arch's vibration spectrum against the continuum, solved here, against the rod's
//! generalized eigenvalues (its Hessian against its mass matrix) at phi = 0: the in-plane,
//! inextensional vibration of a clamped circular arch of opening angle pi (by shooting, and by
//! a Rayleigh–Ritz method as a check), and the out-of-plane (lateral and twist) vibration about
//! the untwisted arch from the linearized Kirchhoff energy with the arch's prestress and the
//! section's rotary inertia (by Rayleigh–Ritz, `out_of_plane_ritz`). A stiffness (A2, C), the
//! mass or the rotary inertia 1 % off in the rod fails them.
//!
//! ## The continuum
//! An inextensible Euler–Bernoulli arch of radius `R`, bending stiffness `A2` in its plane and
//! mass `rho A` per length, at `theta` in `[-pi/2, pi/2]`: with `u(theta)` the tangential
//! displacement, the radial one is `w = -u'` (no stretching), and the free vibrations at
//! angular frequency `omega` satisfy (Love; Den Hartog 1928)
//!
//! `u^(6) + 2 u^(4) + u'' = Omega² (u'' - u)`, `Omega² = rho A R⁴ omega² / A2`,
//!
//! whose periodic solutions `sin(n theta)` on a whole ring give the classical
//! `Omega² = n² (n² - 1)² / (n² + 1)` (held below). Clamped ends hold `u`, `w` and the section's
//! rotation, so `u = u' = u'' = 0` at `theta = ±pi/2`. The solutions split into `u` even and
//! odd in `theta`; each is shot from `theta = 0` with three free initial values (the others
//! zero by parity) by a classical Runge–Kutta scheme of 4000 steps, and `Omega` is where the
//! 3 x 3 matrix of the end values `(u, u', u'')` is singular (bisection to 1e-13).
//!
//! ## The rod
//! The model's in-plane modes at phi = 0 (the arch's plane is `x`-`z`; their `y` motion and
//! twists vanish there by symmetry) and its out-of-plane ones (only `y` motion and twists)
//! come from the dense generalized eigenproblem. The model
//! stretches (`E w h`), which the continuum does not: a relative shift of order
//! `A2 / (E w h R²) = h² / (12 R²)` = 3e-7 here, below the tolerances. Its discretization
//! (lumped masses, discrete curvatures) converges like `N⁻²`.

mod common;

use nalgebra::DMatrix;

const HALF: f64 = std::f64::consts::FRAC_PI_2;

/// `y' = f(y)` for `y = (u, u', ..., u^(5))`.
fn rhs(y: &[f64; 6], omega2: f64) -> [f64; 6] {
    let u6 = -2.0 * y[4] - y[2] + omega2 * (y[2] - y[0]);
    [y[1], y[2], y[3], y[4], y[5], u6]
}

/// `(u, u', u'')` at `theta = pi/2` from `y0` at 0, by `steps` Runge–Kutta steps.
fn shoot(y0: [f64; 6], omega2: f64, steps: usize) -> [f64; 3] {
    let h = HALF / steps as f64;
    let mut y = y0;
    let add = |y: &[f64; 6], k: &[f64; 6], s: f64| std::array::from_fn(|i| y[i] + s * k[i]);
    for _ in 0..steps {
        let k1 = rhs(&y, omega2);
        let k2 = rhs(&add(&y, &k1, 0.5 * h), omega2);
        let k3 = rhs(&add(&y, &k2, 0.5 * h), omega2);
        let k4 = rhs(&add(&y, &k3, h), omega2);
        y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    [y[0], y[1], y[2]]
}

/// The determinant of the clamped end's values for `u` even (`u(0)`, `u''(0)`, `u''''(0)`
/// free) or odd (`u'(0)`, `u'''(0)`, `u^(5)(0)` free).
fn clamped(omega: f64, even: bool, steps: usize) -> f64 {
    let omega2 = omega * omega;
    let free: [usize; 3] = if even { [0, 2, 4] } else { [1, 3, 5] };
    let cols: Vec<[f64; 3]> = free
        .iter()
        .map(|&k| {
            let mut y0 = [0.0; 6];
            y0[k] = 1.0;
            shoot(y0, omega2, steps)
        })
        .collect();
    DMatrix::from_fn(3, 3, |i, j| cols[j][i]).determinant()
}

/// The lowest `count` values of `Omega` of the clamped semicircular arch, both parities, with
/// `steps` Runge–Kutta steps over the half arch.
fn continuum(count: usize, steps: usize) -> Vec<f64> {
    let mut roots = Vec::new();
    for even in [true, false] {
        let mut a = 0.05;
        let mut fa = clamped(a, even, steps);
        while a < 60.0 {
            let b = a + 0.05;
            let fb = clamped(b, even, steps);
            if fa * fb < 0.0 {
                let (mut lo, mut hi, mut flo) = (a, b, fa);
                while hi - lo > 1e-13 * hi {
                    let mid = 0.5 * (lo + hi);
                    let fm = clamped(mid, even, steps);
                    if fm * flo < 0.0 {
                        hi = mid;
                    } else {
                        (lo, flo) = (mid, fm);
                    }
                }
                roots.push(0.5 * (lo + hi));
            }
            (a, fa) = (b, fb);
        }
    }
    roots.sort_by(f64::total_cmp);
    roots.truncate(count);
    roots
}

/// The lowest `count` in-plane (or out-of-plane) `Omega` of the rod of `n` segments at phi = 0.
fn rod_modes(n: usize, count: usize, in_plane: bool) -> Vec<f64> {
    let cfg = common::kirchhoff(|c| c.segments = n);
    let mut s = common::solver(&cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let modes = common::generalized_modes(&mut s, &mut st);
    let free = s.model.free_range();
    let m = s.mass_free();
    // Omega from the ribbon's parameters (not the model's stiffnesses, whose error the
    // comparison is to catch): A2 = E w h³ / 12, the rod's.
    let r = &cfg.ribbon;
    let a2 = r.young_modulus * r.width * r.thickness.powi(3) / 12.0;
    let scale = r.density * r.width * r.thickness * r.arch_radius.powi(4) / a2;
    modes
        .iter()
        .filter(|(_, v)| {
            // In the arch's plane: no kinetic energy in `y` or in the twists.
            let (mut out, mut all) = (0.0, 0.0);
            for (i, (x, m)) in v.iter().zip(m).enumerate() {
                let dof = free.start + i;
                let e = m * x * x;
                all += e;
                if ribbon_actuator::rod::is_twist(dof) || dof % ribbon_actuator::rod::DOF_BLOCK == 1 {
                    out += e;
                }
            }
            if in_plane {
                out < 1e-12 * all
            } else {
                out > (1.0 - 1e-12) * all
            }
        })
        .map(|(lambda, _)| (lambda * scale).sqrt())
        .take(count)
        .collect()
}

/// Gauss–Legendre nodes and weights on [-1, 1] (`n` points, Newton on `P_n`).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 1..n {
                    let p2 = ((2 * k + 1) as f64 * x * p1 - k as f64 * p0) / (k + 1) as f64;
                    (p0, p1) = (p1, p2);
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// `P_k(x)` and its first three derivatives for `k < count`.
fn legendre(count: usize, x: f64) -> Vec<[f64; 4]> {
    let mut p = vec![[1.0, 0.0, 0.0, 0.0], [x, 1.0, 0.0, 0.0]];
    for k in 1..count.max(2) - 1 {
        let (a, b) = (p[k], p[k - 1]);
        let (kf, c) = (k as f64, (2 * k + 1) as f64);
        let next = [
            (c * x * a[0] - kf * b[0]) / (kf + 1.0),
            (c * (a[0] + x * a[1]) - kf * b[1]) / (kf + 1.0),
            (c * (2.0 * a[1] + x * a[2]) - kf * b[2]) / (kf + 1.0),
            (c * (3.0 * a[2] + x * a[3]) - kf * b[3]) / (kf + 1.0),
        ];
        p.push(next);
    }
    p.truncate(count);
    p
}

/// The basis `(1 - x²)^power P_k(x)`, `k < count`, and its first three derivatives in `x`.
fn basis(power: i32, count: usize, x: f64) -> Vec<[f64; 4]> {
    // (1 - x²)^power as a polynomial, and its derivatives at x.
    let mut coef = vec![1.0];
    for _ in 0..power {
        let mut next = vec![0.0; coef.len() + 2];
        for (i, c) in coef.iter().enumerate() {
            next[i] += c;
            next[i + 2] -= c;
        }
        coef = next;
    }
    let g: [f64; 4] = std::array::from_fn(|d| {
        coef.iter()
            .enumerate()
            .filter(|(i, _)| *i >= d)
            .map(|(i, c)| c * (0..d).map(|j| (i - j) as f64).product::<f64>() * x.powi((i - d) as i32))
            .sum()
    });
    let binom = [
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0, 0.0],
        [1.0, 2.0, 1.0, 0.0],
        [1.0, 3.0, 3.0, 1.0],
    ];
    legendre(count, x)
        .iter()
        .map(|p| std::array::from_fn(|n| (0..=n).map(|i| binom[n][i] * g[i] * p[n - i]).sum()))
        .collect()
}

/// The lowest `count` square roots of the generalized eigenvalues of `k q = mu m q`.
fn generalized(k: &DMatrix<f64>, m: &DMatrix<f64>, count: usize) -> Vec<f64> {
    let l = m.clone().cholesky().expect("a positive definite mass").l();
    let li = l.try_inverse().expect("an invertible factor");
    let s = &li * k * li.transpose();
    let s = (&s + s.transpose()) * 0.5;
    let mut mu: Vec<f64> = s.symmetric_eigen().eigenvalues.iter().map(|x| x.sqrt()).collect();
    mu.sort_by(f64::total_cmp);
    mu.truncate(count);
    mu
}

/// The in-plane problem by Rayleigh–Ritz, an independent check of the shooting: `u` in the
/// basis `(1 - x²)³ P_k` (which holds `u = u' = u'' = 0` at the clamps), `theta = pi x / 2`;
/// the energy `∫ (u''' + u')² dtheta` against `∫ (u² + u'²) dtheta` (the bending of
/// `w = -u'`, the kinetic energy of `u` and `w`), whose stationarity is the equation above.
fn in_plane_ritz(degree: usize, count: usize) -> Vec<f64> {
    let d = 2.0 / std::f64::consts::PI;
    let (mut k, mut m) = (DMatrix::zeros(degree, degree), DMatrix::zeros(degree, degree));
    for (x, wq) in gauss_legendre(degree + 20) {
        let b = basis(3, degree, x);
        let w = wq / d;
        for i in 0..degree {
            let (ci, ui, u1i) = (b[i][3] * d * d * d + b[i][1] * d, b[i][0], b[i][1] * d);
            for j in 0..degree {
                let (cj, uj, u1j) = (b[j][3] * d * d * d + b[j][1] * d, b[j][0], b[j][1] * d);
                k[(i, j)] += w * ci * cj;
                m[(i, j)] += w * (ui * uj + u1i * u1j);
            }
        }
    }
    generalized(&k, &m, count)
}

/// The out-of-plane modes by Rayleigh–Ritz: the lateral displacement `v = R vt` along the
/// binormal and the section's rotation `beta` about the tangent, linearized about the
/// untwisted arch (curvature `1/R`, no warping, no shear). The curvature about the normal is
/// `(vt'' + beta) / R`, the twist `(beta' - vt') / R` (both vanish for a rigid rotation about a
/// diameter, `vt = beta = sin(theta)`); the energy `∫ a (vt'' + beta)² + c (beta' - vt')²` with
/// `a = A1 / A2`, `c = C / A2` against `∫ vt² + j beta²` with the section's rotary inertia
/// `j = I_p / (A R²)`. Clamped: `vt = vt' = beta = 0`, held by the bases `(1 - x²)² P_k` and
/// `(1 - x²) P_k`. `Omega² = rho A R⁴ omega² / A2` as in the plane. The ribbon is straight
/// at rest and bent into the arch, so the arch carries the moment `A2 / R`, whose product with
/// the second-order part of the in-plane curvature adds `-(vt'² + beta²) - 2 vt'' beta` to the
/// energy (src/theory.rs expands the same energy for the statics; without these terms the
/// lowest mode comes out 3.5 % below the rod's, with them within 1e-7 of its extrapolation).
fn out_of_plane_ritz(a: f64, c: f64, j: f64, degree: usize, count: usize) -> Vec<f64> {
    let d = 2.0 / std::f64::consts::PI;
    let n = 2 * degree;
    let (mut k, mut m) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    for (x, wq) in gauss_legendre(degree + 20) {
        let bv = basis(2, degree, x);
        let bb = basis(1, degree, x);
        let w = wq / d;
        // Per basis function: (curvature, twist, displacement or rotation, inertia weight,
        // vt', vt'', beta).
        let rows: Vec<[f64; 7]> = (0..n)
            .map(|i| {
                if i < degree {
                    let f = bv[i];
                    [f[2] * d * d, -f[1] * d, f[0], 1.0, f[1] * d, f[2] * d * d, 0.0]
                } else {
                    let f = bb[i - degree];
                    [f[0], f[1] * d, f[0], j, 0.0, 0.0, f[0]]
                }
            })
            .collect();
        for (p, rp) in rows.iter().enumerate() {
            for (q, rq) in rows.iter().enumerate() {
                let prestress = -rp[4] * rq[4] - rp[6] * rq[6] - rp[5] * rq[6] - rp[6] * rq[5];
                k[(p, q)] += w * (a * rp[0] * rq[0] + c * rp[1] * rq[1] + prestress);
                if (p < degree) == (q < degree) {
                    m[(p, q)] += w * rp[3] * rp[2] * rq[2];
                }
            }
        }
    }
    generalized(&k, &m, count)
}

#[test]
fn the_shooting_gives_the_rings_inextensional_frequencies() {
    // On the whole ring `u = sin(n theta)` solves the equation with Omega² = n²(n²-1)²/(n²+1):
    // the residual of the sixth-order equation at that Omega, through the scheme's rhs.
    for n in 2..6 {
        let n2 = (n * n) as f64;
        let omega2 = n2 * (n2 - 1.0).powi(2) / (n2 + 1.0);
        let t: f64 = 0.3;
        let nf = n as f64;
        let y = [
            (nf * t).sin(),
            nf * (nf * t).cos(),
            -n2 * (nf * t).sin(),
            -n2 * nf * (nf * t).cos(),
            n2 * n2 * (nf * t).sin(),
            n2 * n2 * nf * (nf * t).cos(),
        ];
        let u6 = -n2 * n2 * n2 * (nf * t).sin();
        assert!((rhs(&y, omega2)[5] - u6).abs() < 1e-9 * u6.abs(), "n = {n}");
    }
}

/// The lowest four in-plane modes against the rod's: the shooting's own error first (2000
/// against 4000 Runge–Kutta steps agree within 1e-10; the scheme's error goes like the fourth
/// power of the step). A mass or an in-plane bending stiffness 1 % off moves the frequencies
/// by 0.5 % and fails it.
#[test]
fn in_plane_modes_converge_to_the_continuum() {
    let exact = continuum(4, 4000);
    for (a, b) in exact.iter().zip(continuum(4, 2000)) {
        assert!((a / b - 1.0).abs() < 1e-10, "the continuum's own error: {a} vs {b}");
    }
    converges("in plane", &exact, true);
}

/// The two continuum solutions of the plane agree: the shooting and the Rayleigh–Ritz method
/// with 20 Legendre polynomials (measured within 1e-13; held to 1e-9). And the out-of-plane
/// Ritz values with 16 and 24 polynomials agree within 1e-8 (measured 4e-10): the method's own
/// error, far below the comparisons' 2e-5. (Past 30 polynomials the basis's conditioning
/// shows: 1e-8 at 40.)
#[test]
fn the_continuum_solutions_agree() {
    for (a, b) in continuum(4, 4000).iter().zip(in_plane_ritz(20, 4)) {
        assert!((a / b - 1.0).abs() < 1e-9, "shooting {a}, Ritz {b}");
    }
    let (a, c, j) = out_of_plane_coefficients();
    for (x, y) in out_of_plane_ritz(a, c, j, 16, 4)
        .iter()
        .zip(out_of_plane_ritz(a, c, j, 24, 4))
    {
        assert!((x / y - 1.0).abs() < 1e-8, "Ritz 16 {x}, 24 {y}");
    }
}

/// `A1 / A2`, `C / A2` and `I_p / (A R²)` of the default ribbon as a Kirchhoff rod, from its
/// parameters: `A1 = E h w³ / 12`, `A2 = E w h³ / 12`, `C = E w h³ / (6 (1 + nu))` (the
/// thin strip's) and the section's polar moment `A (w² + h²) / 12`.
fn out_of_plane_coefficients() -> (f64, f64, f64) {
    let r = common::kirchhoff(|_| {}).ribbon;
    let j = (r.width.powi(2) + r.thickness.powi(2)) / (12.0 * r.arch_radius.powi(2));
    ((r.width / r.thickness).powi(2), 2.0 / (1.0 + r.poisson_ratio), j)
}

/// Both spectra against the rod at N = 50, 100 and 200: second-order convergence (error
/// ratios within 3.5-4.5; measured 3.88-4.34 in the plane, 4.00-4.01 out of it for the
/// lowest), Richardson's extrapolation from N = 100 and 200 within 2e-5 (measured at most
/// 9.9e-6 in the plane, 1e-7 for the lowest out of it), N = 200 within 3e-4.
fn converges(name: &str, exact: &[f64], in_plane: bool) {
    let ns = [50usize, 100, 200];
    let runs: Vec<Vec<f64>> = ns.iter().map(|&n| rod_modes(n, exact.len(), in_plane)).collect();
    let error = |r: &[f64], k: usize| r[k] / exact[k] - 1.0;
    for k in 0..exact.len() {
        for w in [0, 1] {
            let ratio = error(&runs[w], k) / error(&runs[w + 1], k);
            assert!(
                (3.5..4.5).contains(&ratio),
                "{name} mode {k}: error ratio {ratio} from N = {} to {}",
                ns[w],
                ns[w + 1]
            );
        }
        let richardson = (4.0 * runs[2][k] - runs[1][k]) / 3.0;
        let e = richardson / exact[k] - 1.0;
        assert!(
            e.abs() < 2e-5,
            "{name} mode {k}: extrapolated {richardson} vs {} ({e:e})",
            exact[k]
        );
        assert!(
            error(&runs[2], k).abs() < 3e-4,
            "{name} mode {k} at N = 200: {}",
            runs[2][k]
        );
        // The period in units of the paper's t_b = R² / (h v_s): with A2 = E w h³ / 12,
        // omega = Omega / (sqrt(12) t_b).
        let period = 2.0 * std::f64::consts::PI * 12f64.sqrt() / exact[k];
        eprintln!(
            "{name} mode {}: Omega {:.6} (N = 50, 100, 200: {:.3e}, {:.3e}, {:.3e}; extrapolated {e:.1e}), period {period:.4} t_b",
            k + 1,
            exact[k],
            error(&runs[0], k),
            error(&runs[1], k),
            error(&runs[2], k)
        );
    }
}

/// The out-of-plane (lateral and twist) modes about the untwisted arch, with the arch's
/// prestress and the section's rotary inertia, against the rod's; a twist stiffness or a
/// rotary inertia 1 % off moves them by 0.1-0.5 % and fails it.
#[test]
fn out_of_plane_modes_converge_to_the_continuum() {
    let (a, c, j) = out_of_plane_coefficients();
    converges("out of plane", &out_of_plane_ritz(a, c, j, 20, 4), false);
}

/// The lowest mode (the in-plane sway, held against the continuum above) of the rod at N = 50
/// and phi = 0, from the dense eigenproblem: the solver, the equilibrium, `omega` (rad/s),
/// the period (s), the mode's shape (free DOFs, M-normalised) and its coordinate.
fn sway_mode() -> (
    ribbon_actuator::solver::Solver,
    ribbon_actuator::rod::RodState,
    f64,
    f64,
    Vec<f64>,
    Coordinate,
) {
    let cfg = common::kirchhoff(|c| {
        c.segments = 50;
        c.damping.drag = 0.0;
    });
    let mut s = common::solver(&cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let (lambda, mode) = common::generalized_modes(&mut s, &mut st).swap_remove(0);
    let coordinate = Coordinate {
        first: s.model.free_range().start,
        weights: s.mass_free().iter().zip(&mode).map(|(m, v)| m * v).collect(),
    };
    let omega = lambda.sqrt();
    (s, st, omega, 2.0 * std::f64::consts::PI / omega, mode, coordinate)
}

/// A mode's coordinate `φᵀ M x` over the free DOFs.
struct Coordinate {
    /// The first free DOF.
    first: usize,
    /// `M φ`.
    weights: Vec<f64>,
}

impl Coordinate {
    /// Of `x` (all DOFs) less `base` (none: of `x` itself).
    fn of(&self, x: &[f64], base: Option<&[f64]>) -> f64 {
        let f0 = self.first;
        self.weights
            .iter()
            .enumerate()
            .map(|(k, w)| (x[f0 + k] - base.map_or(0.0, |b| b[f0 + k])) * w)
            .sum()
    }
}

/// The period a scheme gives a linear oscillator of angular frequency `omega` at step `h`,
/// from the phase `theta` of its amplification per step (the principal root): the schemes'
/// theory, not a run. On the first-order form `y' = i omega y`, `z = h i omega`:
/// - implicit Euler (BDF1): `1 / (1 - z)`;
/// - BDF2: the root near 1 of `(3 - 2z) x² - 4x + 1 = 0`, `(2 + sqrt(1 + 2z)) / (3 - 2z)`;
/// - Newmark's average acceleration (the trapezoidal rule): `(1 + z/2) / (1 - z/2)`;
/// - symplectic Euler: `cos theta = 1 - (omega h)² / 2`.
fn scheme_period(integrator: ribbon_actuator::config::Integrator, omega: f64, h: f64) -> f64 {
    use nalgebra::Complex;
    use ribbon_actuator::config::Integrator;
    let z = Complex::new(0.0, omega * h);
    let one = Complex::new(1.0, 0.0);
    let theta = match integrator {
        Integrator::ImplicitEuler => (one / (one - z)).arg(),
        Integrator::Bdf2 => ((2.0 * one + (one + 2.0 * z).sqrt()) / (3.0 * one - 2.0 * z)).arg(),
        Integrator::Newmark => ((one + z / 2.0) / (one - z / 2.0)).arg(),
        Integrator::Symplectic => (1.0 - (omega * h).powi(2) / 2.0).acos(),
    };
    2.0 * std::f64::consts::PI * h / theta
}

/// Each integrator's period of a small free vibration in the sway mode against what its
/// scheme gives that mode's frequency (`scheme_period`), at `omega h` = 2 pi / 40 for the
/// implicit ones (their period errors there, the scheme's against the exact mode's: implicit
/// Euler 0.82 %, BDF2 0.80 %, Newmark 0.21 %, all far above the tolerance) and below the
/// explicit one's stability limit for symplectic Euler (1.4e-9 there). Measured from the
/// upward zero crossings of the mode's coordinate (20 periods, 4 for the explicit scheme's
/// short steps; the zero of the cubic through four steps): within 1e-5 of the scheme's period
/// (measured 4.8e-7 for implicit Euler, whose damping flattens the last crossings, and below
/// 2e-8 for the others; the amplitude's nonlinearity, 1e-5 of R, is far below). A measured
/// period off the scheme's says the integrator is not the scheme it claims; with the sway
/// mode's frequency held against the continuum above, it is the integrators' absolute test.
#[test]
fn integrators_give_their_schemes_period_of_the_sway_mode() {
    use ribbon_actuator::config::{Integrator, SimConfig};
    use ribbon_actuator::dynamics::{DynState, Dynamics};
    let (mut s, st, omega, period, mode, coordinate) = sway_mode();
    let proj = |q: &[f64]| coordinate.of(q, Some(&st.q));
    let l_over_vs = s.model.rest_length / s.model.ribbon.sound_speed();
    for integrator in [
        Integrator::ImplicitEuler,
        Integrator::Bdf2,
        Integrator::Newmark,
        Integrator::Symplectic,
    ] {
        let h = match integrator {
            Integrator::Symplectic => 0.9 * l_over_vs,
            _ => period / 40.0,
        };
        let mut d = DynState::at_rest(st.clone(), 0.0);
        s.advance(&mut d.rod, &mode, 1e-5 / s.size_of(&mode));
        let mut dy = Dynamics::new(integrator, SimConfig::default_config().damping);
        dy.damping.drag = 0.0;
        let periods = if integrator == Integrator::Symplectic {
            4.5
        } else {
            20.5
        };
        let steps = (periods * period / h) as usize;
        let mut history: Vec<f64> = vec![proj(&d.rod.q)];
        let mut crossings = Vec::new();
        for n in 1..=steps {
            dy.step(&mut s, &mut d, st.stage, h).unwrap();
            history.push(proj(&d.rod.q));
            let k = history.len();
            if k >= 4 && history[k - 3] < 0.0 && history[k - 2] >= 0.0 {
                // The zero of the cubic through the last four values, by Newton from the
                // linear interpolation (between the second and third of them).
                let y = [history[k - 4], history[k - 3], history[k - 2], history[k - 1]];
                let cubic = |t: f64| {
                    // Lagrange on the nodes -1, 0, 1, 2 (t in steps from the second).
                    let l = [
                        -t * (t - 1.0) * (t - 2.0) / 6.0,
                        (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0,
                        -(t + 1.0) * t * (t - 2.0) / 2.0,
                        (t + 1.0) * t * (t - 1.0) / 6.0,
                    ];
                    l.iter().zip(&y).map(|(l, y)| l * y).sum::<f64>()
                };
                let mut t = -y[1] / (y[2] - y[1]);
                for _ in 0..20 {
                    let d = (cubic(t + 1e-7) - cubic(t - 1e-7)) / 2e-7;
                    t -= cubic(t) / d;
                }
                crossings.push((n as f64 - 2.0 + t) * h);
            }
        }
        let n = crossings.len();
        assert!(n >= 4, "{integrator:?}: {n} crossings");
        let measured = (crossings[n - 1] - crossings[1]) / (n - 2) as f64;
        let expected = scheme_period(integrator, omega, h);
        eprintln!(
            "{integrator:?}: omega h {:.4}, period {measured:.9e} against the scheme's {expected:.9e} ({:.1e}; the exact mode's {period:.9e}, {:.1e})",
            omega * h,
            measured / expected - 1.0,
            measured / period - 1.0
        );
        assert!(
            (measured / expected - 1.0).abs() < 1e-5,
            "{integrator:?}: period {measured} against the scheme's {expected}"
        );
    }
}

/// The adaptive BDF2 on a small free vibration in the sway mode, against the scheme it claims
/// to be: the variable-step BDF2 of the textbook (Hairer and Wanner, III.5) on the mode's
/// oscillator `y'' = -omega² y`, each step by the rule docs/dynamics.md states (implicit
/// Euler at the start and after a step more than 2.4 times the one before, else BDF2 with the
/// step ratio), taken from the rod's own mode coordinate and velocity before it with the
/// rod's accepted step. The rod's step ends where the scheme's does within 1e-4 of the
/// amplitude (measured 4.3e-5 and 4.7e-5 as round-off moved the path): its Newton iteration
/// stops when its estimated remaining correction, the largest over the DOFs, is a tenth of
/// the local-error tolerance (here 1e-5 of the amplitude), and the mode's coordinate sums
/// such errors over the nodes. The step
/// ratio 1 % off in the rod's weights moves a step by 9e-4 of the amplitude; `alpha0` 0.1 %
/// off or `alpha2` 1 % off and the steps fail outright. The period is the exact
/// mode's within what the tolerance allows: a step's phase error is at most its local
/// error over the amplitude, at most twice the tolerance (tests/dynamics.rs holds that), so
/// the period is off by at most the steps in a period times that over 2 pi.
#[test]
fn the_adaptive_bdf2_is_the_variable_step_scheme_on_the_sway_mode() {
    use ribbon_actuator::config::{Integrator, SimConfig};
    use ribbon_actuator::dynamics::{DynState, Dynamics, StagePath, StepControl};
    let (mut s, st, omega, period, mode, coordinate) = sway_mode();
    // The largest node displacement, relative to R, and the tolerance a ten-thousandth of it
    // (the default's share for a motion of the size of R).
    let amplitude = 1e-5;
    let tolerance = 1e-4 * amplitude;
    let mut d = DynState::at_rest(st.clone(), 0.0);
    s.advance(&mut d.rod, &mode, amplitude / s.size_of(&mode));
    let control = StepControl {
        adaptive: true,
        tolerance,
        max_dt: period / 4.0,
    };
    let mut dy = Dynamics::with_control(Integrator::Bdf2, SimConfig::default_config().damping, control);
    dy.damping.drag = 0.0;
    let path = StagePath {
        t0: 0.0,
        t1: 0.0,
        from: st.stage,
        to: st.stage,
    };
    let end = 10.0 * period;
    let y0 = coordinate.of(&d.rod.q, Some(&st.q));
    let (mut times, mut y, mut v, mut steps) = (vec![0.0], vec![y0], vec![0.0], Vec::new());
    while d.time < end * (1.0 - 1e-12) {
        let stats = dy.advance_adaptive(&mut s, &mut d, &path, end).unwrap();
        steps.push(stats.dt);
        times.push(d.time);
        y.push(coordinate.of(&d.rod.q, Some(&st.q)));
        v.push(coordinate.of(&d.v, None));
    }
    // Each step of the scheme from the rod's history: (y, v) on y' = v, v' = -omega² y.
    let mut worst: f64 = 0.0;
    for (n, &h) in steps.iter().enumerate() {
        let (a0, a1, a2) = match n.checked_sub(1).map(|m| h / steps[m]) {
            Some(w) if w <= 2.4 => ((1.0 + 2.0 * w) / (1.0 + w), -(1.0 + w), w * w / (1.0 + w)),
            _ => (1.0, -1.0, 0.0),
        };
        // h y' = a0 y_{n+1} + a1 y_n + a2 y_{n-1}, likewise v: a 2x2 linear solve of
        // a0 y1 - h v1 = ry, h omega² y1 + a0 v1 = rv.
        let (ym, vm) = if a2 == 0.0 { (0.0, 0.0) } else { (y[n - 1], v[n - 1]) };
        let ry = -(a1 * y[n] + a2 * ym);
        let rv = -(a1 * v[n] + a2 * vm);
        let det = a0 * a0 + h * h * omega * omega;
        let y1 = (a0 * ry + h * rv) / det;
        let v1 = (a0 * rv - h * omega * omega * ry) / det;
        worst = worst
            .max((y[n + 1] - y1).abs() / y0.abs())
            .max((v[n + 1] - v1).abs() / (omega * y0.abs()));
    }
    // The period from the upward zero crossings (linear interpolation: at some 90 steps a
    // period, its error is below 1e-6 of the period).
    let crossings: Vec<f64> = (1..y.len())
        .filter(|&k| y[k - 1] < 0.0 && y[k] >= 0.0)
        .map(|k| times[k - 1] + (times[k] - times[k - 1]) * y[k - 1] / (y[k - 1] - y[k]))
        .collect();
    let n = crossings.len();
    let measured = (crossings[n - 1] - crossings[0]) / (n - 1) as f64;
    let per_period = steps.len() as f64 * period / end;
    let allowed = per_period * 2.0 * tolerance / amplitude / (2.0 * std::f64::consts::PI);
    eprintln!(
        "adaptive BDF2: {} steps ({per_period:.1} a period, omega h {:.4} to {:.4}); each off the scheme by at most {worst:.2e} of the amplitude; period {measured:.9e} against the mode's {period:.9e} ({:.2e}, at most {allowed:.2e})",
        steps.len(),
        omega * steps.iter().copied().fold(f64::INFINITY, f64::min),
        omega * steps.iter().copied().fold(0.0, f64::max),
        measured / period - 1.0,
    );
    assert!(worst < 1e-4, "a step off the scheme's by {worst:.2e} of the amplitude");
    assert!(
        (measured / period - 1.0).abs() < allowed,
        "period {measured} against the mode's {period}"
    );
}
