//! The linear solve of each Newmark step: K^ x = rhs with K^ fixed for the whole run
//! (docs/model.md section 5).
//!
//! [`SparseCholesky`] is the production path: K^ assembled as a sparse (tridiagonal)
//! matrix, factored once with faer's simplicial sparse Cholesky in the identity
//! ordering, and solved in place with the stored factor, sequentially, with no
//! allocation per solve. [`DenseCholesky`] is faer's dense LL^T, kept as a reference
//! that the sparse path is tested against.
//!
//! The factor of a tridiagonal matrix in the identity ordering is bidiagonal: column j
//! of L holds L_jj and L_{j+1,j}. The per-step solve therefore runs as a bidiagonal
//! substitution over faer's factor values, in exactly the operations and order of
//! faer's simplicial solve (so the results are bit-identical, which a test checks), but
//! without its general sparse indexing, and for the axial and torsional fields
//! interleaved in one loop so that their two dependency chains overlap
//! ([`LinearSolver::solve_pair_in_place`]). `benches/solve.rs` measures both.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::simplicial::{
    self, EliminationTreeRef, SimplicialLltRef, SymbolicSimplicialCholesky,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, MatMut, Par, Side};

/// A symmetric positive definite tridiagonal matrix could not be factored.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the effective stiffness matrix is not positive definite: {0}")]
pub struct FactorError(pub String);

/// A factorisation of a symmetric positive definite tridiagonal matrix that solves
/// in place, as many times as asked, without allocating.
pub trait LinearSolver: Sized {
    /// Factors the matrix with diagonal `diag` and off-diagonal `off` (A_{i,i+1}).
    fn factor(diag: &[f64], off: &[f64]) -> Result<Self, FactorError>;
    /// Overwrites `rhs` with A^-1 rhs.
    fn solve_in_place(&mut self, rhs: &mut [f64]);

    /// Solves two systems at once: `x` with `self`, `y` with `other`. The default
    /// solves them one after the other.
    fn solve_pair_in_place(&mut self, x: &mut [f64], other: &mut Self, y: &mut [f64]) {
        self.solve_in_place(x);
        other.solve_in_place(y);
    }

    /// The bidiagonal factor, (1 / L_jj, L_{j+1,j}), where the solver has one: the step
    /// then fuses its substitutions with the assembly and the correction
    /// (`newmark::Field`). `None`: the step solves with [`LinearSolver::solve_in_place`].
    fn bidiagonal(&self) -> Option<(&[f64], &[f64])> {
        None
    }
}

/// faer's simplicial sparse LL^T of a tridiagonal matrix, identity ordering.
#[derive(Clone)]
pub struct SparseCholesky {
    symbolic: SymbolicSimplicialCholesky<usize>,
    values: Vec<f64>,
    /// 1 / L_jj, as faer's solve computes it.
    inv_diag: Vec<f64>,
    /// L_{j+1,j}, with a trailing 0.
    sub: Vec<f64>,
}

impl SparseCholesky {
    /// Solves with faer's general simplicial solve (`solve_in_place_with_conj`, `Par::Seq`,
    /// no workspace). [`LinearSolver::solve_in_place`] gives the same bits, faster.
    pub fn solve_in_place_with_faer(&self, rhs: &mut [f64]) {
        let n = rhs.len();
        let llt = SimplicialLltRef::<'_, usize, f64>::new(&self.symbolic, &self.values);
        // The simplicial solve needs no workspace (its scratch requirement is empty).
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            MemStack::new(&mut []),
        );
    }
}

fn upper_triangle(diag: &[f64], off: &[f64]) -> Result<SparseColMat<usize, f64>, FactorError> {
    let n = diag.len();
    let mut triplets = Vec::with_capacity(2 * n);
    for (i, &d) in diag.iter().enumerate() {
        triplets.push(Triplet::new(i, i, d));
    }
    for (i, &o) in off.iter().enumerate() {
        triplets.push(Triplet::new(i, i + 1, o));
    }
    SparseColMat::try_new_from_triplets(n, n, &triplets)
        .map_err(|e| FactorError(format!("assembly failed: {e:?}")))
}

impl LinearSolver for SparseCholesky {
    fn factor(diag: &[f64], off: &[f64]) -> Result<Self, FactorError> {
        let n = diag.len();
        let upper = upper_triangle(diag, off)?;
        let nnz = upper.compute_nnz();
        let mut mem = MemBuffer::new(StackReq::any_of(&[
            simplicial::prefactorize_symbolic_cholesky_scratch::<usize>(n, nnz),
            simplicial::factorize_simplicial_symbolic_cholesky_scratch::<usize>(n),
            simplicial::factorize_simplicial_numeric_llt_scratch::<usize, f64>(n),
        ]));
        let stack = MemStack::new(&mut mem);
        let mut etree = vec![0isize; n];
        let mut col_counts = vec![0usize; n];
        simplicial::prefactorize_symbolic_cholesky(&mut etree, &mut col_counts, upper.symbolic(), stack);
        // SAFETY: `etree` was filled by `prefactorize_symbolic_cholesky` for this matrix.
        let etree_ref = unsafe { EliminationTreeRef::from_inner(&etree) };
        let symbolic = simplicial::factorize_simplicial_symbolic_cholesky(
            upper.symbolic(),
            etree_ref,
            &col_counts,
            stack,
        )
        .map_err(|e| FactorError(format!("symbolic factorisation failed: {e:?}")))?;
        let mut values = vec![0.0; symbolic.len_val()];
        simplicial::factorize_simplicial_numeric_llt::<usize, f64>(
            &mut values,
            upper.as_ref(),
            LltRegularization::default(),
            &symbolic,
            stack,
        )
        .map_err(|e| FactorError(format!("{e:?}")))?;
        // Read the bidiagonal factor out of faer's compressed columns.
        let (col_ptr, row_idx) = (symbolic.col_ptr(), symbolic.row_idx());
        let mut inv_diag = vec![0.0; n];
        let mut sub = vec![0.0; n];
        for j in 0..n {
            let (start, end) = (col_ptr[j], col_ptr[j + 1]);
            if row_idx[start] != j || end - start > 2 || (end - start == 2 && row_idx[start + 1] != j + 1) {
                return Err(FactorError("the factor is not bidiagonal".into()));
            }
            inv_diag[j] = values[start].recip();
            if end - start == 2 {
                sub[j] = values[start + 1];
            }
        }
        Ok(SparseCholesky { symbolic, values, inv_diag, sub })
    }

    #[inline]
    fn bidiagonal(&self) -> Option<(&[f64], &[f64])> {
        Some((&self.inv_diag, &self.sub))
    }

    #[inline]
    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        let (d, l) = (&self.inv_diag[..n], &self.sub[..n]);
        // L y = b: y_j = b_j / L_jj, then b_{j+1} -= L_{j+1,j} y_j.
        for j in 0..n - 1 {
            let yj = rhs[j] * d[j];
            rhs[j] = yj;
            rhs[j + 1] -= l[j] * yj;
        }
        rhs[n - 1] *= d[n - 1];
        // L^T x = y: x_j = (y_j - L_{j+1,j} x_{j+1}) / L_jj.
        rhs[n - 1] *= d[n - 1];
        for j in (0..n - 1).rev() {
            rhs[j] = (rhs[j] - l[j] * rhs[j + 1]) * d[j];
        }
    }

    #[inline]
    fn solve_pair_in_place(&mut self, x: &mut [f64], other: &mut Self, y: &mut [f64]) {
        let n = x.len();
        if y.len() != n {
            self.solve_in_place(x);
            other.solve_in_place(y);
            return;
        }
        let (dx, lx) = (&self.inv_diag[..n], &self.sub[..n]);
        let (dy, ly) = (&other.inv_diag[..n], &other.sub[..n]);
        let (x, y) = (&mut x[..n], &mut y[..n]);
        // The same operations as `solve_in_place`, two independent chains per iteration.
        for j in 0..n - 1 {
            let xj = x[j] * dx[j];
            let yj = y[j] * dy[j];
            x[j] = xj;
            y[j] = yj;
            x[j + 1] -= lx[j] * xj;
            y[j + 1] -= ly[j] * yj;
        }
        x[n - 1] *= dx[n - 1];
        y[n - 1] *= dy[n - 1];
        x[n - 1] *= dx[n - 1];
        y[n - 1] *= dy[n - 1];
        for j in (0..n - 1).rev() {
            x[j] = (x[j] - lx[j] * x[j + 1]) * dx[j];
            y[j] = (y[j] - ly[j] * y[j + 1]) * dy[j];
        }
    }
}

/// faer's dense LL^T: O(n^3) to factor, O(n^2) to solve. A reference, not for production.
pub struct DenseCholesky {
    llt: faer::linalg::solvers::Llt<f64>,
}

impl LinearSolver for DenseCholesky {
    fn factor(diag: &[f64], off: &[f64]) -> Result<Self, FactorError> {
        let n = diag.len();
        let a = Mat::<f64>::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => diag[i],
            1 => off[i.min(j)],
            _ => 0.0,
        });
        let llt = a.llt(Side::Lower).map_err(|e| FactorError(format!("{e:?}")))?;
        Ok(DenseCholesky { llt })
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        self.llt.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, 1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual(diag: &[f64], off: &[f64], x: &[f64], b: &[f64]) -> f64 {
        let n = diag.len();
        (0..n)
            .map(|i| {
                let mut ax = diag[i] * x[i];
                if i > 0 {
                    ax += off[i - 1] * x[i - 1];
                }
                if i + 1 < n {
                    ax += off[i] * x[i + 1];
                }
                (ax - b[i]).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn sparse_and_dense_cholesky_solve_the_same_system() {
        let n = 12;
        let diag: Vec<f64> = (0..n).map(|i| 4.0 + i as f64).collect();
        let off: Vec<f64> = (0..n - 1).map(|i| -1.0 - 0.1 * i as f64).collect();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut xs = b.clone();
        let mut sparse = SparseCholesky::factor(&diag, &off).unwrap();
        sparse.solve_in_place(&mut xs);
        // The bidiagonal substitution gives faer's solve to the bit.
        let mut xf = b.clone();
        sparse.solve_in_place_with_faer(&mut xf);
        assert_eq!(
            xs.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            xf.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        // And two systems solved together give the same bits as one at a time.
        let mut other =
            SparseCholesky::factor(&diag.iter().map(|d| d + 1.0).collect::<Vec<_>>(), &off).unwrap();
        let (mut p, mut q) = (b.clone(), b.clone());
        sparse.solve_pair_in_place(&mut p, &mut other, &mut q);
        let mut q1 = b.clone();
        other.solve_in_place(&mut q1);
        assert_eq!(p, xs);
        assert_eq!(q, q1);
        let mut xd = b.clone();
        DenseCholesky::factor(&diag, &off).unwrap().solve_in_place(&mut xd);
        assert!(residual(&diag, &off, &xs, &b) < 1e-14);
        for (s, d) in xs.iter().zip(&xd) {
            assert!((s - d).abs() < 1e-15 * d.abs().max(1.0), "{s} vs {d}");
        }
    }

    #[test]
    fn an_indefinite_matrix_is_an_error_not_a_panic() {
        assert!(SparseCholesky::factor(&[1.0, -1.0], &[0.5]).is_err());
    }
}
