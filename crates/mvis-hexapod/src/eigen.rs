//! Eigenvalues of the isolator's state matrix, robustly, and checked.
//!
//! The state matrix of a fluid-strut isolator spans many decades (pressures in Pa, flows in
//! m³/s) and, with a spinning rotor, carries gyroscopic pairs whose eigenvalues have nearly
//! equal moduli. nalgebra's real Schur iteration (Francis double shift, no exceptional shifts)
//! stalls on some of these matrices and returns nothing; the modes then silently vanished.
//! This module never returns nothing: it tries, in order,
//!
//! 1. nalgebra's real Schur decomposition of the balanced matrix;
//! 2. the EISPACK `hqr` iteration (Francis double shift with exceptional shifts every ten
//!    iterations, Wilkinson 1971) on the balanced Hessenberg form;
//! 3. both again on the unbalanced matrix;
//!
//! and accepts a method's eigenvalues only if all n are finite, come in conjugate pairs, and
//! every one has a small residual: inverse iteration gives a vector v with
//! ‖A·v − λ·v‖ ≤ [`RESIDUAL_TOLERANCE`]·‖A‖·‖v‖. If no method passes, the error says so.

use nalgebra::DMatrix;
use num_complex::Complex64;

/// Largest accepted relative eigenpair residual ‖A·v − λ·v‖ / (‖A‖_F·‖v‖).
pub const RESIDUAL_TOLERANCE: f64 = 1e-8;

/// Why no eigenvalues could be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EigenError {
    /// The matrix holds NaN or infinite entries (an input overflowed).
    #[error(
        "the state matrix has non-finite entries (an input overflows: check masses, stiffnesses and damper parameters for extreme values)"
    )]
    NonFinite,
    /// Every method failed or gave eigenpairs with large residuals.
    #[error("no eigenvalue method converged on the {n}×{n} state matrix ({attempts})")]
    NoConvergence {
        /// The matrix size.
        n: usize,
        /// What each method gave.
        attempts: String,
    },
}

/// Eigenvalues with the method that produced them.
#[derive(Clone, Debug, PartialEq)]
pub struct Eigenvalues {
    /// All n eigenvalues (conjugate pairs both listed).
    pub values: Vec<Complex64>,
    /// Which method gave them (`schur`, `hqr`, `schur (unbalanced)`, `hqr (unbalanced)`).
    pub method: &'static str,
    /// The largest relative residual of the eigenpairs.
    pub max_residual: f64,
}

/// Balances a square matrix by a diagonal similarity D⁻¹·A·D with powers of two
/// (Parlett–Reinsch, as LAPACK's `gebal` without permutations), so that the 1-norms of each
/// row and column (off the diagonal) match: the eigenvalues are unchanged and their rounding
/// errors, which scale with ‖A‖, shrink to the scale of the balanced matrix. Returns the
/// balanced matrix and the diagonal of D. Bounded: at most 100 sweeps, and the scaling of one
/// row is limited to 2^±1000 (a non-finite matrix is returned unchanged).
///
/// nalgebra's `balance_parlett_reinsch` does the same with 2-norms but loops without bound
/// when a norm overflows, which is why this one is kept.
pub fn balance(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut m = a.clone();
    let mut d = vec![1.0; n];
    if !a.iter().all(|v| v.is_finite()) {
        return (m, d);
    }
    let radix = 2.0f64;
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !(c + r).is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let (mut cc, mut rr) = (c, r);
            let mut k = 0;
            while cc < rr / radix && k < 1000 {
                cc *= radix;
                rr /= radix;
                f *= radix;
                k += 1;
            }
            while cc >= rr * radix && k < 2000 {
                cc /= radix;
                rr *= radix;
                f /= radix;
                k += 1;
            }
            if (cc + rr) < 0.95 * s {
                converged = false;
                d[i] *= f;
                for j in 0..n {
                    m[(i, j)] /= f;
                }
                for j in 0..n {
                    m[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    (m, d)
}

/// The eigenvalues of `a`, by the first method whose eigenpairs all pass the residual check.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Eigenvalues, EigenError> {
    let n = a.nrows();
    if !a.iter().all(|v| v.is_finite()) {
        return Err(EigenError::NonFinite);
    }
    if n == 0 {
        return Ok(Eigenvalues {
            values: Vec::new(),
            method: "empty",
            max_residual: 0.0,
        });
    }
    let (balanced, _) = balance(a);
    let norm = a.norm().max(f64::MIN_POSITIVE);
    let mut attempts = Vec::new();
    let candidates: [(&'static str, &DMatrix<f64>, bool); 4] = [
        ("schur", &balanced, false),
        ("hqr", &balanced, true),
        ("schur (unbalanced)", a, false),
        ("hqr (unbalanced)", a, true),
    ];
    for (method, m, use_hqr) in candidates {
        let values = if use_hqr {
            hqr(m)
        } else {
            nalgebra::linalg::Schur::try_new(m.clone(), f64::EPSILON, 10_000)
                .map(|s| s.complex_eigenvalues().iter().copied().collect())
        };
        let Some(values) = values else {
            attempts.push(format!("{method}: did not converge"));
            continue;
        };
        match check(a, norm, &values) {
            Ok(max_residual) => {
                return Ok(Eigenvalues {
                    values,
                    method,
                    max_residual,
                });
            }
            Err(why) => attempts.push(format!("{method}: {why}")),
        }
    }
    Err(EigenError::NoConvergence {
        n,
        attempts: attempts.join("; "),
    })
}

/// Checks a candidate set of eigenvalues: count, finiteness, conjugate pairing and residuals.
/// Returns the largest residual.
fn check(a: &DMatrix<f64>, norm: f64, values: &[Complex64]) -> Result<f64, String> {
    let n = a.nrows();
    if values.len() != n {
        return Err(format!("{} eigenvalues for n = {n}", values.len()));
    }
    if !values.iter().all(|l| l.re.is_finite() && l.im.is_finite()) {
        return Err("non-finite eigenvalue".into());
    }
    // Conjugate pairing: the multiset of values equals that of their conjugates.
    let tol = 1e-6 * values.iter().map(|l| l.norm()).fold(0.0, f64::max);
    for l in values {
        if l.im.abs() > tol {
            let conj = l.conj();
            if !values
                .iter()
                .any(|m| (m - conj).norm() <= tol.max(1e-9 * l.norm()))
            {
                return Err(format!("{l} has no conjugate"));
            }
        }
    }
    let mut worst = 0.0f64;
    for &l in values {
        let r = residual(a, norm, l);
        worst = worst.max(r);
        if !(r <= RESIDUAL_TOLERANCE) {
            return Err(format!("eigenpair at {l:.6e} has residual {r:.2e}"));
        }
    }
    Ok(worst)
}

/// The relative residual ‖A·v − λ·v‖ / (‖A‖·‖v‖) of the vector that two steps of inverse
/// iteration from a generic start reach.
pub fn residual(a: &DMatrix<f64>, norm: f64, lambda: Complex64) -> f64 {
    let n = a.nrows();
    let shift = lambda + Complex64::new(1e-12, 1e-12) * norm.max(lambda.norm());
    let ac = a.map(|v| Complex64::new(v, 0.0));
    let m = DMatrix::from_fn(n, n, |r, c| {
        ac[(r, c)]
            - if r == c {
                shift
            } else {
                Complex64::new(0.0, 0.0)
            }
    });
    let lu = m.lu();
    let mut v = nalgebra::DVector::from_fn(n, |i, _| {
        Complex64::new(1.0 + 0.37 * i as f64, 0.29 - 0.11 * i as f64)
    });
    for _ in 0..3 {
        match lu.solve(&v) {
            Some(x) => {
                let nx = x.norm();
                if !(nx.is_finite() && nx > 0.0) {
                    break;
                }
                v = x / Complex64::new(nx, 0.0);
            }
            None => break,
        }
    }
    let r = &ac * &v - &v * lambda;
    r.norm() / (norm * v.norm())
}

/// Eigenvalues of a real matrix by the EISPACK `hqr` algorithm: reduction to upper
/// Hessenberg form, then the Francis double-shift QR iteration with an exceptional shift
/// after 10, 20, 30, … iterations without deflation (the classical cure for the cycling of
/// plain Francis shifts). Returns `None` after 30·n iterations on one eigenvalue.
pub fn hqr(a: &DMatrix<f64>) -> Option<Vec<Complex64>> {
    let n = a.nrows();
    let h = a.clone().hessenberg().h();
    // 1-based indexing, as in the published algorithm: h(i, j) for i, j in 1..=n.
    let mut m = vec![0.0f64; (n + 1) * (n + 1)];
    let idx = |i: usize, j: usize| i * (n + 1) + j;
    for i in 0..n {
        for j in 0..n {
            m[idx(i + 1, j + 1)] = if i > j + 1 { 0.0 } else { h[(i, j)] };
        }
    }
    let mut wr = vec![0.0f64; n + 1];
    let mut wi = vec![0.0f64; n + 1];
    let mut anorm = 0.0;
    for i in 1..=n {
        for j in i.saturating_sub(1).max(1)..=n {
            anorm += m[idx(i, j)].abs();
        }
    }
    let max_its = 30 * n.max(1);
    let mut nn = n;
    let mut t = 0.0;
    let sign = |a: f64, b: f64| if b >= 0.0 { a.abs() } else { -a.abs() };
    while nn >= 1 {
        let mut its = 0usize;
        loop {
            // Look for a single small subdiagonal element.
            let mut l = nn;
            while l >= 2 {
                let mut s = m[idx(l - 1, l - 1)].abs() + m[idx(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if m[idx(l, l - 1)].abs() + s == s {
                    m[idx(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = m[idx(nn, nn)];
            if l == nn {
                // One root found.
                wr[nn] = x + t;
                wi[nn] = 0.0;
                nn -= 1;
                break;
            }
            let mut y = m[idx(nn - 1, nn - 1)];
            let mut w = m[idx(nn, nn - 1)] * m[idx(nn - 1, nn)];
            if l == nn - 1 {
                // Two roots found.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let mut z = q.abs().sqrt();
                x += t;
                if q >= 0.0 {
                    z = p + sign(z, p);
                    wr[nn - 1] = x + z;
                    wr[nn] = x + z;
                    if z != 0.0 {
                        wr[nn] = x - w / z;
                    }
                    wi[nn - 1] = 0.0;
                    wi[nn] = 0.0;
                } else {
                    wr[nn - 1] = x + p;
                    wr[nn] = x + p;
                    wi[nn - 1] = -z;
                    wi[nn] = z;
                }
                nn = nn.saturating_sub(2);
                break;
            }
            // No roots found yet: continue iterating.
            if its >= max_its {
                return None;
            }
            if its > 0 && its.is_multiple_of(10) {
                // Exceptional shift.
                t += x;
                for i in 1..=nn {
                    m[idx(i, i)] -= x;
                }
                let s = m[idx(nn, nn - 1)].abs() + m[idx(nn - 1, nn - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Form the shift and look for two consecutive small subdiagonal elements.
            let (mut p, mut q, mut r);
            let mut mm = nn - 2;
            loop {
                let z = m[idx(mm, mm)];
                let r0 = x - z;
                let s0 = y - z;
                p = (r0 * s0 - w) / m[idx(mm + 1, mm)] + m[idx(mm, mm + 1)];
                q = m[idx(mm + 1, mm + 1)] - z - r0 - s0;
                r = m[idx(mm + 2, mm + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if mm == l {
                    break;
                }
                let u = m[idx(mm, mm - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs()
                    * (m[idx(mm - 1, mm - 1)].abs() + z.abs() + m[idx(mm + 1, mm + 1)].abs());
                if u + v == v {
                    break;
                }
                mm -= 1;
            }
            for i in mm + 2..=nn {
                m[idx(i, i - 2)] = 0.0;
                if i != mm + 2 {
                    m[idx(i, i - 3)] = 0.0;
                }
            }
            // Double QR step on rows l..nn and columns mm..nn.
            let mut k = mm;
            while k < nn {
                if k != mm {
                    p = m[idx(k, k - 1)];
                    q = m[idx(k + 1, k - 1)];
                    r = if k != nn - 1 {
                        m[idx(k + 2, k - 1)]
                    } else {
                        0.0
                    };
                    x = p.abs() + q.abs() + r.abs();
                    if x != 0.0 {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                let s = sign((p * p + q * q + r * r).sqrt(), p);
                if s != 0.0 {
                    if k == mm {
                        if l != mm {
                            m[idx(k, k - 1)] = -m[idx(k, k - 1)];
                        }
                    } else {
                        m[idx(k, k - 1)] = -s * x;
                    }
                    p += s;
                    x = p / s;
                    y = q / s;
                    let z = r / s;
                    q /= p;
                    r /= p;
                    for j in k..=nn {
                        let mut pp = m[idx(k, j)] + q * m[idx(k + 1, j)];
                        if k != nn - 1 {
                            pp += r * m[idx(k + 2, j)];
                            m[idx(k + 2, j)] -= pp * z;
                        }
                        m[idx(k + 1, j)] -= pp * y;
                        m[idx(k, j)] -= pp * x;
                    }
                    let mmin = if nn < k + 3 { nn } else { k + 3 };
                    for i in l..=mmin {
                        let mut pp = x * m[idx(i, k)] + y * m[idx(i, k + 1)];
                        if k != nn - 1 {
                            pp += z * m[idx(i, k + 2)];
                            m[idx(i, k + 2)] -= pp * r;
                        }
                        m[idx(i, k + 1)] -= pp * q;
                        m[idx(i, k)] -= pp;
                    }
                }
                k += 1;
            }
            if l >= nn - 1 {
                break;
            }
        }
    }
    Some((1..=n).map(|i| Complex64::new(wr[i], wi[i])).collect())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Complex64>) -> Vec<Complex64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// hqr against a matrix with known eigenvalues: a similarity transform of a block
    /// diagonal with real roots and complex pairs.
    #[test]
    fn hqr_finds_known_eigenvalues_of_a_similarity_transform() {
        let n = 8;
        let mut d = DMatrix::zeros(n, n);
        let known = [
            Complex64::new(-1.0, 0.0),
            Complex64::new(-2.5, 0.0),
            Complex64::new(-0.1, 7.0),
            Complex64::new(-0.1, -7.0),
            Complex64::new(-3.0, 40.0),
            Complex64::new(-3.0, -40.0),
            Complex64::new(0.0, 1e3),
            Complex64::new(0.0, -1e3),
        ];
        d[(0, 0)] = -1.0;
        d[(1, 1)] = -2.5;
        for (k, (re, im)) in [(-0.1, 7.0), (-3.0, 40.0), (0.0, 1e3)].iter().enumerate() {
            let o = 2 + 2 * k;
            d[(o, o)] = *re;
            d[(o + 1, o + 1)] = *re;
            d[(o, o + 1)] = *im;
            d[(o + 1, o)] = -*im;
        }
        // A well-conditioned, non-orthogonal similarity.
        let s = DMatrix::from_fn(n, n, |r, c| {
            if r == c {
                2.0
            } else {
                0.3 * (((r * 7 + c * 3) % 5) as f64 - 2.0) / 2.0
            }
        });
        let si = s.clone().try_inverse().unwrap();
        let a = &s * d * si;
        let got = sorted(hqr(&a).unwrap());
        let want = sorted(known.to_vec());
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).norm() <= 1e-9 * w.norm().max(1.0), "{g} vs {w}");
        }
        let e = eigenvalues(&a).unwrap();
        assert!(e.max_residual <= RESIDUAL_TOLERANCE);
    }

    /// A matrix on which plain Francis shifts cycle for ever (the permutation matrix: all
    /// eigenvalues on the unit circle, the textbook case for exceptional shifts).
    #[test]
    fn hqr_converges_where_plain_francis_shifts_cycle() {
        let n = 6;
        let a = DMatrix::from_fn(n, n, |r, c| if r == (c + 1) % n { 1.0 } else { 0.0 });
        let got = hqr(&a).unwrap();
        for l in &got {
            assert!((l.norm() - 1.0).abs() < 1e-10, "{l}");
            // λ^6 = 1.
            assert!((l.powu(6) - Complex64::new(1.0, 0.0)).norm() < 1e-9, "{l}");
        }
        let e = eigenvalues(&a).unwrap();
        assert_eq!(e.values.len(), n);
    }

    #[test]
    fn non_finite_matrices_are_an_error_not_a_hang() {
        let mut a = DMatrix::from_element(4, 4, 1.0);
        a[(1, 2)] = f64::INFINITY;
        assert_eq!(eigenvalues(&a), Err(EigenError::NonFinite));
        let (b, d) = balance(&a);
        assert_eq!(d, vec![1.0; 4]);
        assert_eq!(b[(1, 2)], f64::INFINITY);
        // Entries whose row sums overflow: balance must return.
        let mut c = DMatrix::from_element(4, 4, 1e-300);
        c[(0, 1)] = 1e308;
        c[(0, 2)] = 1e308;
        let (cb, dc) = balance(&c);
        assert_eq!((cb.nrows(), dc.len()), (4, 4));
    }
}
