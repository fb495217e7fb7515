//! Dense linear algebra the learners run once per update, in storage the
//! caller keeps from update to update, so that an update allocates nothing
//! once warm: least squares by Householder QR (PoWER's quadratic model) and
//! by one-sided Jacobi SVD with the minimum-norm solution (the regressions of
//! eNAC and FDG), and the symmetric eigendecomposition by cyclic Jacobi
//! (PoWER's model curvature, CMA-ES's covariance). `nalgebra`'s
//! decompositions allocate their factors on every call.

/// The least-squares `c` of `x c ≈ y` (`x` row-major, `m × p`, `m ≥ p`) by
/// Householder QR, overwriting `x` and `y`; `false` if `x` is rank deficient.
///
/// Each reflection runs over the rows, so its dot products with the columns
/// right of `k` and its updates of them are contiguous runs the compiler
/// vectorises; every sum still adds its terms in row order from `−0.0`, as
/// `Iterator::sum` does, so the bits are those of the column-at-a-time QR
/// (tested against it).
pub(super) fn householder_least_squares(
    x: &mut [f64],
    y: &mut [f64],
    m: usize,
    p: usize,
    diagonal: &mut Vec<f64>,
    dots: &mut Vec<f64>,
    c: &mut Vec<f64>,
) -> bool {
    if m < p || x.len() != m * p || y.len() != m {
        return false;
    }
    diagonal.clear();
    for k in 0..p {
        let norm = (k..m)
            .map(|r| x[r * p + k] * x[r * p + k])
            .sum::<f64>()
            .sqrt();
        let alpha = if x[k * p + k] > 0.0 { -norm } else { norm };
        diagonal.push(alpha);
        // v = x[k.., k] − α e₁ in column k; H = I − 2 v vᵀ / vᵀv.
        x[k * p + k] -= alpha;
        let vv: f64 = (k..m).map(|r| x[r * p + k] * x[r * p + k]).sum();
        if vv.is_nan() || vv <= 0.0 {
            continue;
        }
        dots.clear();
        dots.resize(p - k - 1, -0.0);
        let mut dot_y = -0.0;
        for (row, yr) in x.chunks_exact(p).zip(y.iter()).skip(k) {
            let v = row[k];
            for (d, xj) in dots.iter_mut().zip(&row[k + 1..]) {
                *d += v * xj;
            }
            dot_y += v * yr;
        }
        for f in dots.iter_mut() {
            *f = 2.0 * *f / vv;
        }
        let f_y = 2.0 * dot_y / vv;
        for (row, yr) in x.chunks_exact_mut(p).zip(y.iter_mut()).skip(k) {
            let (head, tail) = row.split_at_mut(k + 1);
            let v = head[k];
            for (xj, f) in tail.iter_mut().zip(dots.iter()) {
                *xj -= f * v;
            }
            *yr -= f_y * v;
        }
    }
    let largest = diagonal.iter().fold(0.0_f64, |a, d| a.max(d.abs()));
    if !(largest > 0.0 && largest.is_finite())
        || diagonal.iter().any(|d| d.abs() <= 1e-12 * largest)
    {
        return false;
    }
    c.clear();
    c.resize(p, 0.0);
    for i in (0..p).rev() {
        let s: f64 = ((i + 1)..p).map(|j| x[i * p + j] * c[j]).sum();
        c[i] = (y[i] - s) / diagonal[i];
    }
    c.iter().all(|v| v.is_finite())
}

/// The eigen-decomposition of the symmetric `a` (`n × n`, row-major) by
/// cyclic Jacobi rotations: `a` ends diagonal (the eigenvalues), the
/// columns of `v` its eigenvectors.
pub(super) fn symmetric_eigen(a: &mut [f64], v: &mut Vec<f64>, n: usize) {
    v.clear();
    v.resize(n * n, 0.0);
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let scale: f64 = a.iter().map(|x| x * x).sum();
    for _ in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| ((i + 1)..n).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum();
        if off.is_nan() || off <= 1e-30 * scale {
            break;
        }
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
}

/// Singular values at or below this are taken as zero by
/// [`MinNormLeastSquares`], as `nalgebra`'s `SVD::solve(b, 1e-12)` does.
const SINGULAR_FLOOR: f64 = 1e-12;

/// The minimum-norm least-squares solution of `X g ≈ y` by one-sided
/// (Hestenes) Jacobi SVD: rotations of `X`'s columns until every pair is
/// orthogonal, accumulated in `V`; then `g = Σ_i v_i (a_iᵀ y) / σ_i²` over
/// the columns `a_i = σ_i u_i` whose norm `σ_i` is above
/// [`SINGULAR_FLOOR`]. Any shape: a batch with fewer rows than columns, or
/// a rank-deficient one, gets the minimum-norm solution instead of none.
#[derive(Debug, Clone, Default)]
pub(super) struct MinNormLeastSquares {
    /// `X`, column-major, rotated in place.
    columns: Vec<f64>,
    /// `V`, column-major.
    v: Vec<f64>,
    solution: Vec<f64>,
}

impl MinNormLeastSquares {
    /// `g` for `X` = `rows` (one row a sample, all of `rows[0]`'s length)
    /// with a column of ones appended if `offset`; `None` for no rows, rows
    /// of other lengths, a length other than `y`'s, or anything not finite.
    pub(super) fn solve(&mut self, rows: &[Vec<f64>], y: &[f64], offset: bool) -> Option<&[f64]> {
        let m = rows.len();
        let n = rows.first()?.len();
        let p = n + usize::from(offset);
        if m == 0 || p == 0 || y.len() != m || rows.iter().any(|r| r.len() != n) {
            return None;
        }
        self.columns.clear();
        for c in 0..n {
            self.columns.extend(rows.iter().map(|r| r[c]));
        }
        if offset {
            self.columns.extend(std::iter::repeat_n(1.0, m));
        }
        if !self.columns.iter().chain(y).all(|x| x.is_finite()) {
            return None;
        }
        self.v.clear();
        self.v.resize(p * p, 0.0);
        for i in 0..p {
            self.v[i * p + i] = 1.0;
        }
        for _sweep in 0..60 {
            let mut rotated = false;
            for i in 0..p {
                for j in (i + 1)..p {
                    let (a_i, a_j) = pair(&mut self.columns, m, i, j);
                    let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                    for (x, z) in a_i.iter().zip(a_j.iter()) {
                        alpha += x * x;
                        beta += z * z;
                        gamma += x * z;
                    }
                    if gamma == 0.0 || gamma.abs() <= 1e-15 * (alpha * beta).sqrt() {
                        continue;
                    }
                    rotated = true;
                    let zeta = (beta - alpha) / (2.0 * gamma);
                    let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                    let c = 1.0 / (1.0 + t * t).sqrt();
                    let s = c * t;
                    rotate(a_i, a_j, c, s);
                    let (v_i, v_j) = pair(&mut self.v, p, i, j);
                    rotate(v_i, v_j, c, s);
                }
            }
            if !rotated {
                break;
            }
        }
        self.solution.clear();
        self.solution.resize(p, 0.0);
        for i in 0..p {
            let a_i = &self.columns[i * m..(i + 1) * m];
            let norm2: f64 = a_i.iter().map(|x| x * x).sum();
            if norm2.sqrt() <= SINGULAR_FLOOR {
                continue;
            }
            let f = a_i.iter().zip(y).map(|(a, y)| a * y).sum::<f64>() / norm2;
            for (g, v) in self.solution.iter_mut().zip(&self.v[i * p..(i + 1) * p]) {
                *g += f * v;
            }
        }
        self.solution
            .iter()
            .all(|g| g.is_finite())
            .then_some(self.solution.as_slice())
    }
}

/// Columns `i < j` (each `len` long) of the column-major `x`, both mutable.
fn pair(x: &mut [f64], len: usize, i: usize, j: usize) -> (&mut [f64], &mut [f64]) {
    let (left, right) = x.split_at_mut(j * len);
    (&mut left[i * len..(i + 1) * len], &mut right[..len])
}

/// `(a, b) ← (c a − s b, s a + c b)`.
fn rotate(a: &mut [f64], b: &mut [f64], c: f64, s: f64) {
    for (x, z) in a.iter_mut().zip(b.iter_mut()) {
        let (xa, zb) = (*x, *z);
        *x = c * xa - s * zb;
        *z = s * xa + c * zb;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The column-at-a-time Householder QR the row-wise one must match bit for bit.
    fn column_least_squares(x: &mut [f64], y: &mut [f64], m: usize, p: usize) -> Option<Vec<f64>> {
        let mut diagonal = Vec::new();
        for k in 0..p {
            let norm = (k..m)
                .map(|r| x[r * p + k] * x[r * p + k])
                .sum::<f64>()
                .sqrt();
            let alpha = if x[k * p + k] > 0.0 { -norm } else { norm };
            diagonal.push(alpha);
            x[k * p + k] -= alpha;
            let vv: f64 = (k..m).map(|r| x[r * p + k] * x[r * p + k]).sum();
            if vv.is_nan() || vv <= 0.0 {
                continue;
            }
            for j in (k + 1)..p {
                let dot: f64 = (k..m).map(|r| x[r * p + k] * x[r * p + j]).sum();
                let f = 2.0 * dot / vv;
                for r in k..m {
                    x[r * p + j] -= f * x[r * p + k];
                }
            }
            let dot: f64 = (k..m).map(|r| x[r * p + k] * y[r]).sum();
            let f = 2.0 * dot / vv;
            for r in k..m {
                y[r] -= f * x[r * p + k];
            }
        }
        let largest = diagonal.iter().fold(0.0_f64, |a, d| a.max(d.abs()));
        if !(largest > 0.0 && largest.is_finite())
            || diagonal.iter().any(|d| d.abs() <= 1e-12 * largest)
        {
            return None;
        }
        let mut c = vec![0.0; p];
        for i in (0..p).rev() {
            let s: f64 = ((i + 1)..p).map(|j| x[i * p + j] * c[j]).sum();
            c[i] = (y[i] - s) / diagonal[i];
        }
        c.iter().all(|v| v.is_finite()).then_some(c)
    }

    #[test]
    fn the_row_wise_qr_gives_the_bits_of_the_column_wise_one() {
        let mut state = 7_u64;
        // SplitMix64, uniform in [0, 1).
        let mut uniform = move || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            (z ^ (z >> 31)) as f64 / 2f64.powi(64)
        };
        let (mut diagonal, mut dots, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for (m, p) in [(1, 1), (5, 3), (30, 21), (99, 66), (12, 12)] {
            for sparse in [false, true] {
                let mut x: Vec<f64> = (0..m * p)
                    .map(|_| {
                        let v = 6.0 * uniform() - 3.0;
                        match uniform() {
                            u if sparse && u < 0.3 => 0.0,
                            u if sparse && u < 0.6 => -0.0,
                            _ => v,
                        }
                    })
                    .collect();
                let mut y: Vec<f64> = (0..m).map(|_| 10.0 * uniform() - 5.0).collect();
                let (mut x_ref, mut y_ref) = (x.clone(), y.clone());
                let reference = column_least_squares(&mut x_ref, &mut y_ref, m, p);
                let solved = householder_least_squares(
                    &mut x,
                    &mut y,
                    m,
                    p,
                    &mut diagonal,
                    &mut dots,
                    &mut c,
                );
                assert_eq!(solved, reference.is_some(), "{m} × {p}, sparse {sparse}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&x), bits(&x_ref), "{m} × {p}");
                assert_eq!(bits(&y), bits(&y_ref), "{m} × {p}");
                if let Some(reference) = reference {
                    assert_eq!(bits(&c), bits(&reference), "{m} × {p}");
                }
            }
        }
    }

    fn nalgebra_min_norm(rows: &[Vec<f64>], y: &[f64], offset: bool) -> Vec<f64> {
        let (m, n) = (rows.len(), rows[0].len());
        let x = nalgebra::DMatrix::<f64>::from_fn(m, n + usize::from(offset), |r, c| {
            if c == n {
                1.0
            } else {
                rows[r][c]
            }
        });
        let y = nalgebra::DVector::from_column_slice(y);
        x.svd(true, true)
            .solve(&y, 1e-12)
            .unwrap()
            .iter()
            .copied()
            .collect()
    }

    #[test]
    fn the_jacobi_svd_gives_nalgebras_minimum_norm_solution() {
        let mut state = 11_u64;
        let mut uniform = move || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            (z ^ (z >> 31)) as f64 / 2f64.powi(64) * 2.0 - 1.0
        };
        let mut solver = MinNormLeastSquares::default();
        // Over- and under-determined, square, and rank deficient (a repeated
        // column, a zero column, rows fewer than columns).
        for (m, n, offset) in [
            (15, 10, true),
            (15, 10, false),
            (11, 10, true),
            (5, 10, true),
            (1, 3, false),
            (40, 25, true),
        ] {
            for damage in 0..3 {
                let mut rows: Vec<Vec<f64>> = (0..m)
                    .map(|_| (0..n).map(|_| 100.0 * uniform()).collect())
                    .collect();
                for row in &mut rows {
                    match damage {
                        1 => row[n - 1] = row[0],
                        2 => row[n / 2] = 0.0,
                        _ => {}
                    }
                }
                let y: Vec<f64> = (0..m).map(|_| 3.0e4 * uniform()).collect();
                let ours = solver.solve(&rows, &y, offset).unwrap().to_vec();
                let theirs = nalgebra_min_norm(&rows, &y, offset);
                let scale = theirs.iter().fold(1e-300_f64, |a, g| a.max(g.abs()));
                for (a, b) in ours.iter().zip(&theirs) {
                    assert!(
                        (a - b).abs() <= 1e-9 * scale,
                        "{m} × {n}, damage {damage}: {a} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_jacobi_svd_refuses_what_it_cannot_solve() {
        let mut solver = MinNormLeastSquares::default();
        let rows = vec![vec![1.0, 2.0], vec![3.0, 4.0]];
        assert!(solver.solve(&[], &[], true).is_none());
        assert!(solver.solve(&rows, &[1.0], true).is_none());
        assert!(solver
            .solve(&[vec![1.0, 2.0], vec![3.0]], &[1.0, 2.0], true)
            .is_none());
        assert!(solver.solve(&rows, &[f64::NAN, 1.0], true).is_none());
        assert!(solver
            .solve(
                &[vec![1.0, f64::INFINITY], vec![3.0, 4.0]],
                &[1.0, 2.0],
                false
            )
            .is_none());
        assert!(solver.solve(&rows, &[1.0, 2.0], false).is_some());
    }
}
