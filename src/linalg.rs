//! Symmetric banded matrices and their `L D Lᵀ` factorization.
//!
//! The Hessian of a discrete elastic rod with the degrees of freedom interleaved as
//! `(x_0, theta_0, x_1, theta_1, ...)` couples only entries within 10 places of the
//! diagonal, so it is stored as its lower band and factorized in `O(n b²)`.
//!
//! The factorization is `A = L D Lᵀ` without pivoting. By Sylvester's law of inertia the
//! number of negative entries of `D` is the number of negative eigenvalues of `A`, which is
//! how the stability of an equilibrium is counted. Without pivoting the factorization of an
//! indefinite matrix can be inaccurate; the solvers use it for solves only on definite (or
//! shifted-definite) matrices and for inertia counts.

use crate::Real;

/// A symmetric matrix stored as its lower band of half-bandwidth `bw` (by default, empty).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BandMatrix {
    n: usize,
    bw: usize,
    /// Row-major: `data[i * (bw + 1) + k] = A[i][i - k]`, `k = 0..=bw`.
    data: Vec<Real>,
}

impl BandMatrix {
    /// A zero `n × n` matrix with half-bandwidth `bw`.
    pub fn zeros(n: usize, bw: usize) -> Self {
        Self {
            n,
            bw,
            data: vec![0.0; n * (bw + 1)],
        }
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.bw
    }

    /// Sets every entry to zero.
    pub fn clear(&mut self) {
        self.data.fill(0.0);
    }

    /// `A[i][j]` (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> Real {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > self.bw {
            0.0
        } else {
            self.data[i * (self.bw + 1) + (i - j)]
        }
    }

    /// Adds `v` to `A[i][j]` (and so to `A[j][i]`), for `i >= j`, `i - j <= bw`.
    #[inline]
    pub fn add_lower(&mut self, i: usize, j: usize, v: Real) {
        debug_assert!(i >= j && i - j <= self.bw);
        self.data[i * (self.bw + 1) + (i - j)] += v;
    }

    /// Adds `s * d[i]` to each diagonal entry `i` (a shift by a diagonal matrix).
    pub fn add_diagonal(&mut self, d: &[Real], s: Real) {
        for (i, di) in d.iter().enumerate() {
            self.data[i * (self.bw + 1)] += s * di;
        }
    }

    /// Multiplies every entry by `s`.
    pub fn scale(&mut self, s: Real) {
        self.data.iter_mut().for_each(|x| *x *= s);
    }

    /// `y = A x`.
    pub fn mul_vec(&self, x: &[Real], y: &mut [Real]) {
        y.fill(0.0);
        for i in 0..self.n {
            let row = &self.data[i * (self.bw + 1)..(i + 1) * (self.bw + 1)];
            let xi = x[i];
            let mut acc = row[0] * xi;
            for k in 1..self.bw.min(i) + 1 {
                let j = i - k;
                acc += row[k] * x[j];
                y[j] += row[k] * xi;
            }
            y[i] += acc;
        }
    }

    /// The principal sub-matrix of rows and columns `lo..hi`, into `out` (resized).
    pub fn principal_block_into(&self, lo: usize, hi: usize, out: &mut BandMatrix) {
        let n = hi - lo;
        if out.n != n || out.bw != self.bw {
            *out = BandMatrix::zeros(n, self.bw);
        }
        let w = self.bw + 1;
        out.data.copy_from_slice(&self.data[lo * w..hi * w]);
        // The first rows of the block must not reach left of `lo`.
        for i in 0..self.bw.min(n) {
            for k in (i + 1)..=self.bw {
                out.data[i * w + k] = 0.0;
            }
        }
    }
}

/// `A = L D Lᵀ` of a [`BandMatrix`], with `L` unit lower triangular of the same band.
#[derive(Debug, Clone, PartialEq)]
pub struct BandLdlt {
    /// `L` below the diagonal in the band layout of [`BandMatrix`]; the diagonal slot holds
    /// `D`.
    f: BandMatrix,
    negative: usize,
    zero: usize,
    work: Vec<Real>,
}

impl BandLdlt {
    /// An empty factorization, to be filled by [`BandLdlt::factor`].
    pub fn new() -> Self {
        Self {
            f: BandMatrix::zeros(0, 0),
            negative: 0,
            zero: 0,
            work: Vec::new(),
        }
    }

    /// Factorizes `a` in `O(n bw²)`, reusing this value's storage.
    pub fn factor(&mut self, a: &BandMatrix) {
        if self.f.n != a.n || self.f.bw != a.bw {
            self.f = a.clone();
        } else {
            self.f.data.copy_from_slice(&a.data);
        }
        let (n, bw) = (a.n, a.bw);
        let w = bw + 1;
        let scale = (0..n).map(|i| a.data[i * w].abs()).fold(0.0, Real::max);
        let tiny = 1e-300_f64.max(Real::EPSILON * 1e-4 * scale);
        let data = &mut self.f.data[..];
        let (negative, zero) = if bw == crate::rod::BANDWIDTH {
            factor_fixed::<{ crate::rod::BANDWIDTH }>(data, n, tiny)
        } else {
            factor_general(data, n, bw, tiny, &mut self.work)
        };
        self.negative = negative;
        self.zero = zero;
    }

    /// Number of negative pivots, i.e. negative eigenvalues of the factorized matrix.
    pub fn negative_pivots(&self) -> usize {
        self.negative
    }

    /// Number of (numerically) zero pivots.
    pub fn zero_pivots(&self) -> usize {
        self.zero
    }

    /// Solves `A x = b` in place.
    pub fn solve_in_place(&self, b: &mut [Real]) {
        solve_general(&self.f.data, self.f.n, self.f.bw, b);
    }

    /// Solves `A x = a` and `A y = b` in place, in one pass over the factors: the same
    /// operations on each vector as [`BandLdlt::solve_in_place`] (so the same results to the
    /// bit), the two forward substitutions' dependent chains interleaved.
    pub fn solve_pair_in_place(&self, a: &mut [Real], b: &mut [Real]) {
        solve_pair(&self.f.data, self.f.n, self.f.bw, a, b);
    }
}

/// The pivot `d` as used: a zero or non-finite one replaced by a tiny one of its sign, so
/// that the factorization stays usable; and whether it was replaced.
#[inline]
fn usable_pivot(d: Real, tiny: Real) -> (Real, bool) {
    if d.abs() <= tiny || !d.is_finite() {
        (if d < 0.0 { -1e-300 } else { 1e-300 }, true)
    } else {
        (d, false)
    }
}

/// `L D Lᵀ` in place of the band layout of [`BandMatrix`] (`data`, dimension `n`,
/// half-bandwidth `bw`), right-looking: pivot `j`, then the rank-one update of the trailing
/// band triangle. Returns the counts of negative and of zero pivots.
fn factor_general(data: &mut [Real], n: usize, bw: usize, tiny: Real, col: &mut Vec<Real>) -> (usize, usize) {
    let w = bw + 1;
    col.resize(w, 0.0);
    let (mut negative, mut zero) = (0, 0);
    // (Exclusive ranges throughout: inclusive ones compile to slow loops here.)
    for j in 0..n {
        let (d, replaced) = usable_pivot(data[j * w], tiny);
        zero += usize::from(replaced);
        negative += usize::from(d < 0.0);
        data[j * w] = d;
        let m = bw.min(n - 1 - j);
        let inv = 1.0 / d;
        // col[t] = A[j + t][j]; L[j + t][j] = col[t] / d.
        for t in 1..m + 1 {
            let idx = (j + t) * w + t;
            col[t] = data[idx];
            data[idx] *= inv;
        }
        // A[j + t][j + u] -= col[t] col[u] / d for 1 <= u <= t <= m, stored at
        // data[(j + t) w + (t - u)]: row[k] pairs with col[t - k], k = 0..t.
        for t in 1..m + 1 {
            let f = col[t] * inv;
            let row = &mut data[(j + t) * w..(j + t) * w + t];
            let c = &col[1..t + 1];
            for (k, a) in row.iter_mut().enumerate() {
                *a -= f * c[t - 1 - k];
            }
        }
    }
    (negative, zero)
}

/// [`factor_general`] for the half-bandwidth `B` known at compile time, the same
/// operations in the same order (so the same result to the bit): the pivot's column is
/// kept reversed, `r[B + 1 - t] = A[j + t][j]`, so that each row of the update pairs with
/// a contiguous run of it, and the loops over the band have fixed bounds away from the end.
fn factor_fixed<const B: usize>(data: &mut [Real], n: usize, tiny: Real) -> (usize, usize) {
    let w = B + 1;
    let (mut negative, mut zero) = (0, 0);
    let mut r = [0.0; 16];
    assert!(B < r.len());
    for j in 0..n {
        let (d, replaced) = usable_pivot(data[j * w], tiny);
        zero += usize::from(replaced);
        negative += usize::from(d < 0.0);
        data[j * w] = d;
        let inv = 1.0 / d;
        let m = B.min(n - 1 - j);
        if m == B {
            // Away from the end: the same loops with bounds known at compile time.
            update_fixed::<B>(&mut data[(j + 1) * w..(j + 1 + B) * w], &mut r, inv, B);
        } else {
            update_fixed::<B>(&mut data[(j + 1) * w..(j + 1 + m) * w], &mut r, inv, m);
        }
    }
    (negative, zero)
}

/// The rank-one update of the `m` rows `trailing` below a pivot of inverse `inv` (see
/// [`factor_fixed`]).
#[inline(always)]
fn update_fixed<const B: usize>(trailing: &mut [Real], r: &mut [Real; 16], inv: Real, m: usize) {
    let w = B + 1;
    for t in 1..m + 1 {
        let a = &mut trailing[(t - 1) * w + t];
        r[B + 1 - t] = *a;
        *a *= inv;
    }
    for t in 1..m + 1 {
        let f = r[B + 1 - t] * inv;
        let row = &mut trailing[(t - 1) * w..(t - 1) * w + t];
        for (a, c) in row.iter_mut().zip(&r[B + 1 - t..B + 1]) {
            *a -= f * c;
        }
    }
}

/// Solves with the factors in the layout of [`factor_general`].
fn solve_general(data: &[Real], n: usize, bw: usize, b: &mut [Real]) {
    let w = bw + 1;
    for j in 0..n {
        let mut v = b[j];
        for i in j.saturating_sub(bw)..j {
            v -= data[j * w + (j - i)] * b[i];
        }
        b[j] = v;
    }
    for j in 0..n {
        b[j] /= data[j * w];
    }
    for j in (0..n).rev() {
        let v = b[j];
        for i in j.saturating_sub(bw)..j {
            b[i] -= data[j * w + (j - i)] * v;
        }
    }
}

/// [`solve_general`] for two right-hand sides at once.
fn solve_pair(data: &[Real], n: usize, bw: usize, a: &mut [Real], b: &mut [Real]) {
    let w = bw + 1;
    let (a, b) = (&mut a[..n], &mut b[..n]);
    for j in 0..n {
        let (mut u, mut v) = (a[j], b[j]);
        for i in j.saturating_sub(bw)..j {
            let l = data[j * w + (j - i)];
            u -= l * a[i];
            v -= l * b[i];
        }
        a[j] = u;
        b[j] = v;
    }
    for j in 0..n {
        let d = data[j * w];
        a[j] /= d;
        b[j] /= d;
    }
    for j in (0..n).rev() {
        let (u, v) = (a[j], b[j]);
        for i in j.saturating_sub(bw)..j {
            let l = data[j * w + (j - i)];
            a[i] -= l * u;
            b[i] -= l * v;
        }
    }
}

impl Default for BandLdlt {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn random_band(n: usize, bw: usize, seed: u64, shift: Real) -> (BandMatrix, DMatrix<Real>) {
        let mut s = seed;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as Real / (1u64 << 53) as Real) - 0.5
        };
        let mut b = BandMatrix::zeros(n, bw);
        let mut d = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(bw)..=i {
                let v = rnd() + if i == j { shift } else { 0.0 };
                b.add_lower(i, j, v);
                d[(i, j)] = v;
                d[(j, i)] = v;
            }
        }
        (b, d)
    }

    #[test]
    fn solve_matches_dense_and_inertia_matches_eigenvalues() {
        for (seed, shift) in [(1, 3.0), (2, 0.5), (3, 0.0), (4, -1.0)] {
            let (b, d) = random_band(40, 10, seed, shift);
            let mut f = BandLdlt::new();
            f.factor(&b);
            let eig = d.clone().symmetric_eigenvalues();
            let negatives = eig.iter().filter(|&&x| x < 0.0).count();
            assert_eq!(f.negative_pivots(), negatives, "seed {seed}");
            let rhs: Vec<Real> = (0..40).map(|i| (i as Real).sin()).collect();
            let mut x = rhs.clone();
            f.solve_in_place(&mut x);
            let mut ax = vec![0.0; 40];
            b.mul_vec(&x, &mut ax);
            // Without pivoting the error grows with the pivot growth; the well-shifted
            // cases are accurate to round-off, the indefinite ones to a few digits less.
            let tol = if shift >= 3.0 { 1e-12 } else { 1e-8 };
            for i in 0..40 {
                assert!((ax[i] - rhs[i]).abs() < tol, "seed {seed} row {i}");
            }
        }
    }

    /// The factorization for the rod's bandwidth, with its bounds fixed at compile time,
    /// gives the general one's result to the bit: the same operations in the same order. On
    /// sizes below, at and above the bandwidth, definite, indefinite and singular.
    #[test]
    fn fixed_bandwidth_factorization_equals_the_general_one_to_the_bit() {
        let bw = crate::rod::BANDWIDTH;
        for (seed, n, shift) in [
            (1, 1, 1.0),
            (2, 5, 2.0),
            (3, bw, 0.0),
            (4, bw + 1, -1.0),
            (5, bw + 2, 3.0),
            (6, 40, 0.5),
            (7, 193, 4.0),
            (8, 193, 0.0),
        ] {
            let (mut b, _) = random_band(n, bw, seed, shift);
            if seed == 8 {
                // A zero pivot on the way: a zero first row and column.
                for j in 0..=bw.min(n - 1) {
                    b.data[j * (bw + 1) + j] = 0.0;
                }
            }
            let mut fixed = BandLdlt::new();
            fixed.factor(&b);
            let mut data = b.data.clone();
            let scale = (0..n).map(|i| b.data[i * (bw + 1)].abs()).fold(0.0, Real::max);
            let tiny = 1e-300_f64.max(Real::EPSILON * 1e-4 * scale);
            let counts = factor_general(&mut data, n, bw, tiny, &mut Vec::new());
            assert_eq!(fixed.f.data, data, "seed {seed}, n {n}");
            assert_eq!((fixed.negative_pivots(), fixed.zero_pivots()), counts, "seed {seed}");
            if seed == 8 {
                assert!(fixed.zero_pivots() > 0);
            }
        }
    }

    /// A pivot counts as zero below `1e-4 eps` of the largest diagonal entry, wherever that
    /// entry is (here in the second row, which a wrong stride through the band misses), for
    /// the rod's bandwidth and another.
    #[test]
    fn zero_pivots_are_measured_against_the_largest_diagonal_entry() {
        for bw in [crate::rod::BANDWIDTH, 4] {
            let n = 20;
            // (The threshold is 1e-4 eps 1e6 = 2.2e-14.)
            for (pivot, zeros) in [(1e-15, 1), (1e-13, 0)] {
                let mut b = BandMatrix::zeros(n, bw);
                for i in 0..n {
                    let d = match i {
                        1 => 1e6,
                        10 => pivot,
                        _ => 1.0,
                    };
                    b.add_lower(i, i, d);
                }
                let mut f = BandLdlt::new();
                f.factor(&b);
                assert_eq!(f.zero_pivots(), zeros, "bandwidth {bw}, pivot {pivot:e}");
                assert_eq!(f.negative_pivots(), 0);
            }
        }
    }

    /// Two right-hand sides solved together give each one's single solve to the bit (the
    /// same operations in the same order), on sizes below, at and above the bandwidth.
    #[test]
    fn a_pair_of_solves_equals_two_single_solves_to_the_bit() {
        let bw = crate::rod::BANDWIDTH;
        for (seed, n, shift) in [(1, 1, 1.0), (2, bw, 0.5), (3, bw + 3, -1.0), (4, 193, 4.0)] {
            let (b, _) = random_band(n, bw, seed, shift);
            let mut f = BandLdlt::new();
            f.factor(&b);
            let x0: Vec<Real> = (0..n).map(|i| (i as Real + 0.3).sin()).collect();
            let y0: Vec<Real> = (0..n).map(|i| (1.7 * i as Real).cos()).collect();
            let (mut x1, mut y1) = (x0.clone(), y0.clone());
            f.solve_in_place(&mut x1);
            f.solve_in_place(&mut y1);
            let (mut x2, mut y2) = (x0, y0);
            f.solve_pair_in_place(&mut x2, &mut y2);
            assert_eq!((x1, y1), (x2, y2), "seed {seed}, n {n}");
        }
    }

    #[test]
    fn principal_block_drops_entries_outside() {
        let (b, d) = random_band(30, 4, 9, 2.0);
        let mut blk = BandMatrix::zeros(0, 0);
        b.principal_block_into(5, 20, &mut blk);
        for i in 0..15 {
            for j in 0..15 {
                let expect = if (i as isize - j as isize).abs() <= 4 {
                    d[(i + 5, j + 5)]
                } else {
                    0.0
                };
                assert_eq!(blk.get(i, j), expect);
            }
        }
    }
}
