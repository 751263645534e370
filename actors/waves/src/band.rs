//! A complex banded matrix and its LU factorisation with partial pivoting (LAPACK's `gbtrf`
//! scheme): `n kl (kl + ku)` work instead of a dense `n^3 / 3`.
//!
//! Row i keeps columns `i - kl ..= i + ku + kl`: the band plus the `kl` extra super-diagonals
//! that row interchanges can fill in. Interchanges apply to the columns still to be eliminated
//! only; the multipliers of earlier steps stay where they were computed, and the solve replays
//! the interchanges in order, as `gbtrs` does.

use nalgebra::Complex;
use thiserror::Error;

type C = Complex<f64>;

/// A square band matrix with `kl` sub- and `ku` super-diagonals, factorisable in place.
#[derive(Clone, Debug)]
pub struct BandMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    width: usize,
    data: Vec<C>,
    pivots: Vec<usize>,
    factored: bool,
}

/// Why a band system could not be solved.
#[derive(Debug, Error, PartialEq)]
pub enum BandError {
    /// An entry was added outside the matrix's band.
    #[error("entry ({row}, {col}) lies outside the band (kl {kl}, ku {ku})")]
    OutsideBand {
        /// The entry's row.
        row: usize,
        /// The entry's column.
        col: usize,
        /// The matrix's sub-diagonals.
        kl: usize,
        /// The matrix's super-diagonals.
        ku: usize,
    },
    /// A zero pivot at this step of the elimination: the matrix is singular.
    #[error("the matrix is singular at pivot {0}")]
    Singular(usize),
    /// The right-hand side's length is not the matrix's order.
    #[error("right-hand side has {got} entries, the matrix {want} rows")]
    WrongLength {
        /// Entries in the right-hand side.
        got: usize,
        /// Rows of the matrix.
        want: usize,
    },
    /// A solve was asked of a matrix not yet factorised.
    #[error("the matrix is not factorised yet")]
    NotFactored,
}

impl BandMatrix {
    /// A zero matrix of order `n`.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> BandMatrix {
        let width = 2 * kl + ku + 1;
        BandMatrix {
            n,
            kl,
            ku,
            width,
            data: vec![C::new(0.0, 0.0); n * width],
            pivots: vec![0; n],
            factored: false,
        }
    }

    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Sets every entry to zero, keeping the storage (one matrix per frequency).
    pub fn clear(&mut self) {
        self.data.fill(C::new(0.0, 0.0));
        self.factored = false;
    }

    fn index(&self, row: usize, col: usize) -> usize {
        row * self.width + (col + self.kl - row)
    }

    /// Adds `value` at (row, col), which must lie in the band.
    pub fn add(&mut self, row: usize, col: usize, value: C) -> Result<(), BandError> {
        if row >= self.n || col >= self.n || col + self.kl < row || col > row + self.ku {
            return Err(BandError::OutsideBand {
                row,
                col,
                kl: self.kl,
                ku: self.ku,
            });
        }
        let at = self.index(row, col);
        self.data[at] += value;
        self.factored = false;
        Ok(())
    }

    /// Factorises in place: P A = L U with row interchanges.
    pub fn factorise(&mut self) -> Result<(), BandError> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        for k in 0..n {
            let last_row = (k + kl).min(n - 1);
            let last_col = (k + kl + ku).min(n - 1);
            let mut pivot = k;
            let mut best = self.data[self.index(k, k)].norm_sqr();
            for r in k + 1..=last_row {
                let value = self.data[self.index(r, k)].norm_sqr();
                if value > best {
                    best = value;
                    pivot = r;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return Err(BandError::Singular(k));
            }
            self.pivots[k] = pivot;
            if pivot != k {
                for col in k..=last_col {
                    let (a, b) = (self.index(k, col), self.index(pivot, col));
                    self.data.swap(a, b);
                }
            }
            let diagonal = self.data[self.index(k, k)];
            let inverse = C::new(1.0, 0.0) / diagonal;
            let row_k = self.index(k, k);
            for r in k + 1..=last_row {
                let at = self.index(r, k);
                let factor = self.data[at] * inverse;
                self.data[at] = factor;
                if factor == C::new(0.0, 0.0) {
                    continue;
                }
                // Columns k+1..=last_col of rows k and r are contiguous in both, and row r's
                // lie after row k's.
                let count = last_col - k;
                let (before, after) = self.data.split_at_mut(at);
                let upper = &before[row_k + 1..row_k + 1 + count];
                for (lower, &upper) in after[1..=count].iter_mut().zip(upper) {
                    *lower -= factor * upper;
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves A x = b in place after [`BandMatrix::factorise`].
    pub fn solve_in_place(&self, b: &mut [C]) -> Result<(), BandError> {
        if !self.factored {
            return Err(BandError::NotFactored);
        }
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        if b.len() != n {
            return Err(BandError::WrongLength {
                got: b.len(),
                want: n,
            });
        }
        for k in 0..n {
            b.swap(k, self.pivots[k]);
            let bk = b[k];
            let last = (k + kl).min(n - 1);
            for (r, value) in b.iter_mut().enumerate().take(last + 1).skip(k + 1) {
                *value -= self.data[self.index(r, k)] * bk;
            }
        }
        for k in (0..n).rev() {
            let last_col = (k + kl + ku).min(n - 1);
            let row = self.index(k, k);
            let mut sum = b[k];
            for offset in 1..=last_col - k {
                sum -= self.data[row + offset] * b[k + offset];
            }
            b[k] = sum / self.data[row];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn c(re: f64, im: f64) -> C {
        C::new(re, im)
    }

    /// A deterministic band matrix that needs pivoting (small diagonal).
    fn sample(n: usize, kl: usize, ku: usize) -> (BandMatrix, DMatrix<C>) {
        let mut band = BandMatrix::zeros(n, kl, ku);
        let mut dense = DMatrix::from_element(n, n, c(0.0, 0.0));
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let x = ((i * 31 + j * 17) % 23) as f64 / 23.0 - 0.5;
                let y = ((i * 7 + j * 13) % 19) as f64 / 19.0 - 0.5;
                let value = if i == j { c(1e-3 * x, y) } else { c(x, y) };
                band.add(i, j, value).unwrap();
                dense[(i, j)] = value;
            }
        }
        (band, dense)
    }

    #[test]
    fn banded_lu_with_pivoting_agrees_with_a_dense_solve() {
        for &(n, kl, ku) in &[(1, 0, 0), (7, 2, 1), (40, 5, 5), (60, 1, 8)] {
            let (mut band, dense) = sample(n, kl, ku);
            let rhs: Vec<C> = (0..n).map(|i| c(i as f64, 1.0 - i as f64 * 0.1)).collect();
            let expected = dense.lu().solve(&DVector::from_vec(rhs.clone())).unwrap();
            band.factorise().unwrap();
            let mut x = rhs;
            band.solve_in_place(&mut x).unwrap();
            let error = x
                .iter()
                .zip(expected.iter())
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(error < 1e-8 * (1.0 + expected.norm()), "n {n}: {error}");
        }
    }

    #[test]
    fn entries_outside_the_band_and_singular_matrices_are_errors() {
        let mut band = BandMatrix::zeros(4, 1, 1);
        assert!(matches!(
            band.add(0, 2, c(1.0, 0.0)),
            Err(BandError::OutsideBand { row: 0, col: 2, .. })
        ));
        assert_eq!(band.factorise(), Err(BandError::Singular(0)));
        let mut x = vec![c(0.0, 0.0); 3];
        assert!(band.solve_in_place(&mut x).is_err());
    }
}
