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

/// A symmetric matrix stored as its lower band of half-bandwidth `bw`.
#[derive(Debug, Clone, PartialEq)]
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
        self.work.resize(w, 0.0);
        self.negative = 0;
        self.zero = 0;
        let scale = (0..n).map(|i| a.data[i * w].abs()).fold(0.0, Real::max);
        let tiny = 1e-300_f64.max(Real::EPSILON * 1e-4 * scale);
        let data = &mut self.f.data[..];
        let col = &mut self.work[..];
        // Right-looking: pivot j, then the rank-one update of the trailing band triangle.
        // (Exclusive ranges throughout: inclusive ones compile to slow loops here.)
        for j in 0..n {
            let mut d = data[j * w];
            if d.abs() <= tiny || !d.is_finite() {
                self.zero += 1;
                // Keep the factorization usable: a tiny pivot of the right sign.
                d = if d < 0.0 { -1e-300 } else { 1e-300 };
            }
            if d < 0.0 {
                self.negative += 1;
            }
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
        let (n, bw) = (self.f.n, self.f.bw);
        let w = bw + 1;
        let data = &self.f.data;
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
