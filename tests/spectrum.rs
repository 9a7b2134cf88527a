//! The arch's vibration spectrum against the continuum: the in-plane, inextensional
//! vibration of a clamped circular arch of opening angle pi, solved here from its
//! differential equation, against the rod's generalized eigenvalues (its Hessian against its
//! mass matrix) at phi = 0.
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
//! twists vanish there by symmetry) come from the dense generalized eigenproblem. The model
//! stretches (`E w h`), which the continuum does not: a relative shift of order
//! `A2 / (E w h R²) = h² / (12 R²)` = 3e-7 here, below the tolerances. Its discretization
//! (lumped masses, discrete curvatures) converges like `N⁻²`.

mod common;

use nalgebra::DMatrix;
use ribbon_actuator::rod::energy::Level;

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

/// The lowest `count` in-plane `Omega` of the rod of `n` segments at phi = 0.
fn rod(n: usize, count: usize) -> Vec<f64> {
    let cfg = common::kirchhoff(|c| c.segments = n);
    let mut s = common::solver(&cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    s.evaluate(&mut st, Level::Hessian);
    let free = s.model.free_range();
    let m = s.mass_free().to_vec();
    let nf = free.len();
    let h = DMatrix::from_fn(nf, nf, |i, j| {
        s.eval.hess.get(free.start + i, free.start + j) / (m[i] * m[j]).sqrt()
    });
    let eig = h.symmetric_eigen();
    let model = &s.model;
    let rho_a = model.ribbon.density * model.ribbon.area();
    let scale = rho_a * model.ribbon.arch_radius.powi(4) / model.a2;
    let mut omegas: Vec<f64> = (0..nf)
        .filter(|&k| {
            // In the arch's plane: no kinetic energy in `y` or in the twists.
            let (mut out, mut all) = (0.0, 0.0);
            for i in 0..nf {
                let dof = free.start + i;
                let e = eig.eigenvectors[(i, k)].powi(2);
                all += e;
                if ribbon_actuator::rod::is_twist(dof) || dof % ribbon_actuator::rod::DOF_BLOCK == 1 {
                    out += e;
                }
            }
            out < 1e-12 * all
        })
        .map(|k| (eig.eigenvalues[k] * scale).sqrt())
        .collect();
    omegas.sort_by(f64::total_cmp);
    omegas.truncate(count);
    omegas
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

/// The lowest four in-plane modes at N = 50, 100 and 200 against the continuum's:
/// - the continuum's own error: 2000 against 4000 Runge–Kutta steps agree within 1e-10
///   (the scheme's error goes like the fourth power of the step);
/// - the rod's error falls like `N⁻²` (measured ratios 3.88-4.34 from one N to the next;
///   held within 3.5-4.5, which neither a first- nor a higher-order scheme would give);
/// - Richardson's extrapolation from N = 100 and 200 is within 2e-5 of the continuum
///   (measured 1.2e-6, 4.9e-6, 3.1e-6 and 9.9e-6: what remains is the next order and the
///   rod's stretching, 3e-7), and N = 200 itself within 3e-4 (measured 2.5e-4 at most).
///
/// A mass or an in-plane bending stiffness 1 % off moves the frequencies by 0.5 % and fails it.
#[test]
fn in_plane_modes_converge_to_the_continuum() {
    let exact = continuum(4, 4000);
    let coarse = continuum(4, 2000);
    for (a, b) in exact.iter().zip(&coarse) {
        assert!((a / b - 1.0).abs() < 1e-10, "the continuum's own error: {a} vs {b}");
    }
    // The classical values of the clamped semicircle (to the digits printed).
    eprintln!("continuum Omega: {exact:?}");
    let ns = [50usize, 100, 200];
    let runs: Vec<Vec<f64>> = ns.iter().map(|&n| rod(n, 4)).collect();
    let error = |r: &[f64], k: usize| r[k] / exact[k] - 1.0;
    for k in 0..4 {
        for w in [0, 1] {
            let ratio = error(&runs[w], k) / error(&runs[w + 1], k);
            assert!(
                (3.5..4.5).contains(&ratio),
                "mode {k}: error ratio {ratio} from N = {} to {}",
                ns[w],
                ns[w + 1]
            );
        }
        let richardson = (4.0 * runs[2][k] - runs[1][k]) / 3.0;
        let e = richardson / exact[k] - 1.0;
        assert!(
            e.abs() < 2e-5,
            "mode {k}: extrapolated {richardson} vs {} ({e:e})",
            exact[k]
        );
        assert!(error(&runs[2], k).abs() < 3e-4, "mode {k} at N = 200: {}", runs[2][k]);
        // The period in units of the paper's t_b = R² / (h v_s): with A2 = E w h³ / 12,
        // omega = Omega / (sqrt(12) t_b).
        let period = 2.0 * std::f64::consts::PI * 12f64.sqrt() / exact[k];
        eprintln!(
            "mode {k}: Omega {:.6} (N = 50, 100, 200: {:.3e}, {:.3e}, {:.3e}; extrapolated {e:.1e}), period {period:.4} t_b",
            exact[k],
            error(&runs[0], k),
            error(&runs[1], k),
            error(&runs[2], k)
        );
    }
}
