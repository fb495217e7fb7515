//! PoWER's learned exploration covariance (`learn --covariance`): `Σ` and
//! its Cholesky factor, the draws `θ + L z`, and the quadratic model of the
//! recent returns whose curvature shapes `Σ` for [`Covariance::Quadratic`](super::learner::Covariance::Quadratic)
//! (least squares by Householder QR, the curvature's eigenvectors by cyclic
//! Jacobi), all in storage kept from update to update so that nothing is
//! allocated per rollout once warm. [`super::power`] decides when they are
//! updated from its remembered rollouts.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::linalg::{householder_least_squares, symmetric_eigen};
use super::sampling::normal;

/// A learned exploration covariance `Σ` (`n × n`, row-major) and its
/// lower Cholesky factor `L`. Read back from a checkpoint, its sizes are
/// checked, so a damaged file is refused rather than indexed out of bounds.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "ExplorationRecord")]
pub struct Exploration {
    pub(super) n: usize,
    pub(super) covariance: Vec<f64>,
    pub(super) factor: Vec<f64>,
    /// `log det Σ` at the start, which [`Covariance::Shape`](super::learner::Covariance::Shape) keeps.
    pub(super) log_det: f64,
    /// [`Covariance::Quadratic`](super::learner::Covariance::Quadratic)'s model of the return.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) model: Option<Model>,
}

/// [`Exploration`] as a checkpoint holds it, before its sizes are checked.
#[derive(Deserialize)]
struct ExplorationRecord {
    n: usize,
    covariance: Vec<f64>,
    factor: Vec<f64>,
    log_det: f64,
    #[serde(default)]
    model: Option<Model>,
}

impl TryFrom<ExplorationRecord> for Exploration {
    type Error = String;

    fn try_from(r: ExplorationRecord) -> Result<Self, Self::Error> {
        let square = r.n.checked_mul(r.n);
        if square != Some(r.covariance.len()) || square != Some(r.factor.len()) {
            return Err(format!(
                "a learned covariance of {} parameters holds {} and {} entries",
                r.n,
                r.covariance.len(),
                r.factor.len()
            ));
        }
        if let Some(m) = &r.model {
            let ring = m.values.len() <= m.capacity
                && Some(m.thetas.len()) == m.values.len().checked_mul(r.n)
                && (m.next < m.capacity || m.next == 0);
            if !ring {
                return Err(format!(
                    "a quadratic model of {} parameters holds {} rollouts of {} values in a ring of {} at {}",
                    r.n,
                    m.values.len(),
                    m.thetas.len(),
                    m.capacity,
                    m.next
                ));
            }
        }
        Ok(Self {
            n: r.n,
            covariance: r.covariance,
            factor: r.factor,
            log_det: r.log_det,
            model: r.model,
        })
    }
}

/// The success rule's target, the fraction of explored rollouts that are
/// the new best ([`Covariance::Quadratic`](super::learner::Covariance::Quadratic)).
pub(super) const MODEL_TARGET: f64 = 2.0 / 11.0;

/// [`Covariance::Quadratic`](super::learner::Covariance::Quadratic)'s state: the last rollouts, and the factor on
/// `Σ` the success rule sets once the model's shape is in use.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct Model {
    /// The last rollouts' `θ` (`n` each) and returns, a ring of `capacity`.
    pub(super) thetas: Vec<f64>,
    pub(super) values: Vec<f64>,
    /// Where the next rollout goes once the ring is full.
    pub(super) next: usize,
    pub(super) capacity: usize,
    /// Updates since the last fit.
    pub(super) since_fit: usize,
    /// Whether `Σ` is the model's shape yet.
    pub(super) shaped: bool,
    /// The success rule's factor on `Σ` (1 until it is shaped).
    pub(super) size: f64,
    #[serde(skip)]
    pub(super) work: ModelWork,
}

impl Model {
    /// Coefficients of a quadratic in `n` variables.
    pub(super) fn terms(n: usize) -> usize {
        (n + 1) * (n + 2) / 2
    }

    pub(super) fn new(n: usize) -> Self {
        let capacity = 3 * Self::terms(n) / 2;
        Self {
            thetas: Vec::with_capacity(capacity * n),
            values: Vec::with_capacity(capacity),
            next: 0,
            capacity,
            since_fit: 0,
            shaped: false,
            size: 1.0,
            work: ModelWork::default(),
        }
    }

    /// Remembers the rollout of `theta`, which returned `value`, over the oldest.
    pub(super) fn push(&mut self, theta: &[f64], value: f64) {
        let n = theta.len();
        if self.values.len() < self.capacity {
            self.thetas.extend_from_slice(theta);
            self.values.push(value);
            return;
        }
        let at = self.next;
        if let Some(slot) = self.thetas.get_mut(at * n..(at + 1) * n) {
            slot.copy_from_slice(theta);
        }
        if let Some(slot) = self.values.get_mut(at) {
            *slot = value;
        }
        self.next = (at + 1) % self.capacity;
    }

    /// One explored rollout of the success rule, `best` whether it is the new best.
    pub(super) fn count(&mut self, best: bool, n: usize) {
        if !self.shaped {
            return;
        }
        let damping = 1.0 + n as f64 / 2.0;
        let step = if best {
            1.0 / damping
        } else {
            -MODEL_TARGET / (damping * (1.0 - MODEL_TARGET))
        };
        self.size = (self.size * libm::exp(step)).clamp(1e-9, 1e3);
    }

    /// `Σ ∝ A⁻¹` (row-major, into `self.work.shape`) with `det Σ = Π σᵢ²`,
    /// `A = −∇²R̂` of the least-squares quadratic in `uᵢ = (θᵢ − meanᵢ) / σᵢ`
    /// (Householder QR of the design, the eigenvectors of `A` by cyclic
    /// Jacobi, all in storage kept from fit to fit); `false` if the model
    /// has no curvature to go by.
    pub(super) fn shape(&mut self, mean: &[f64], sigma: &[f64]) -> bool {
        let n = mean.len();
        let rows = self.values.len();
        let terms = Self::terms(n);
        let w = &mut self.work;
        w.design.clear();
        w.design.resize(rows * terms, 0.0);
        w.rhs.clear();
        w.rhs.extend_from_slice(&self.values);
        for r in 0..rows {
            let (Some(theta), Some(row)) = (
                self.thetas.get(r * n..(r + 1) * n),
                w.design.get_mut(r * terms..(r + 1) * terms),
            ) else {
                return false;
            };
            w.u.clear();
            w.u.extend(
                theta
                    .iter()
                    .zip(mean)
                    .zip(sigma)
                    .map(|((t, m), s)| (t - m) / s),
            );
            row[0] = 1.0;
            row[1..=n].copy_from_slice(&w.u);
            let mut c = 1 + n;
            for (i, x) in w.u.iter().enumerate() {
                for y in &w.u[i..] {
                    row[c] = x * y;
                    c += 1;
                }
            }
        }
        if !householder_least_squares(
            &mut w.design,
            &mut w.rhs,
            rows,
            terms,
            &mut w.diagonal,
            &mut w.dots,
            &mut w.coefficients,
        ) {
            return false;
        }
        w.a.clear();
        w.a.resize(n * n, 0.0);
        let mut c = 1 + n;
        for i in 0..n {
            for j in i..n {
                let h = w.coefficients[c];
                if i == j {
                    w.a[i * n + i] = -2.0 * h;
                } else {
                    w.a[i * n + j] = -h;
                    w.a[j * n + i] = -h;
                }
                c += 1;
            }
        }
        symmetric_eigen(&mut w.a, &mut w.vectors, n);
        let largest = (0..n)
            .map(|k| w.a[k * n + k])
            .fold(f64::NEG_INFINITY, f64::max);
        if !(largest > 0.0 && largest.is_finite()) {
            return false;
        }
        w.values.clear();
        w.values
            .extend((0..n).map(|k| w.a[k * n + k].max(1e-6 * largest)));
        // det Σ_u = 1: Σ_u = g V diag(1/λ) Vᵀ, g the λ's geometric mean.
        let g = libm::exp(w.values.iter().map(|l| libm::log(*l)).sum::<f64>() / n as f64);
        w.shape.clear();
        w.shape.resize(n * n, 0.0);
        for i in 0..n {
            for j in 0..n {
                let su: f64 = (0..n)
                    .map(|k| w.vectors[i * n + k] * w.vectors[j * n + k] * g / w.values[k])
                    .sum();
                w.shape[i * n + j] = sigma[i] * sigma[j] * su;
            }
        }
        w.shape.iter().all(|x| x.is_finite())
    }
}

/// [`Model`]'s storage, kept from fit to fit (what it holds is rewritten
/// by every fit and never reaches a result).
#[derive(Debug, Clone, Default)]
pub(super) struct ModelWork {
    pub(super) design: Vec<f64>,
    pub(super) rhs: Vec<f64>,
    pub(super) diagonal: Vec<f64>,
    pub(super) dots: Vec<f64>,
    pub(super) coefficients: Vec<f64>,
    pub(super) u: Vec<f64>,
    pub(super) a: Vec<f64>,
    pub(super) vectors: Vec<f64>,
    pub(super) values: Vec<f64>,
    pub(super) sigma: Vec<f64>,
    pub(super) shape: Vec<f64>,
    pub(super) factor: Vec<f64>,
}

impl Exploration {
    /// `diag(σᵢ²)`.
    pub(super) fn diagonal(sigma: &[f64]) -> Self {
        let n = sigma.len();
        let mut covariance = vec![0.0; n * n];
        let mut factor = vec![0.0; n * n];
        for (i, s) in sigma.iter().enumerate() {
            covariance[i * n + i] = s * s;
            factor[i * n + i] = *s;
        }
        let log_det = sigma.iter().map(|s| 2.0 * libm::log(*s)).sum();
        Self {
            n,
            covariance,
            factor,
            log_det,
            model: None,
        }
    }

    /// `θ + s L z` over `drawn`, `z` the next `n` deviates of `rng` (the
    /// same draws, in the same order, as a diagonal exploration's).
    pub(super) fn draw_into(
        &self,
        theta: &[f64],
        scale: f64,
        rng: &mut ChaCha8Rng,
        deviates: &mut Vec<f64>,
        drawn: &mut Vec<f64>,
    ) {
        let n = self.n;
        let scale = scale * self.model.as_ref().map_or(1.0, |m| m.size);
        deviates.clear();
        deviates.extend((0..n).map(|_| normal(rng)));
        drawn.clear();
        drawn.extend(theta.iter().enumerate().map(|(i, t)| {
            // A θ longer than Σ (a checkpoint of another run) explores
            // nothing past it rather than reading out of bounds.
            let row = self.factor.get(i * n..i * n + i + 1).unwrap_or(&[]);
            let offset: f64 = row.iter().zip(deviates.iter()).map(|(l, z)| l * z).sum();
            t + scale * offset
        }));
    }

    /// `Σ ← (1 − rate) Σ + rate · estimate / den` (`estimate`'s lower
    /// triangle, row-major) and its factor; with `keep_determinant`
    /// rescaled to the determinant it started with
    /// ([`Covariance::Shape`](super::learner::Covariance::Shape)). A blend
    /// that does not factorise leaves `Σ` as it was (kept in `previous`).
    pub(super) fn blend(
        &mut self,
        estimate: &[f64],
        den: f64,
        rate: f64,
        keep_determinant: bool,
        previous: &mut Vec<f64>,
    ) {
        let n = self.n;
        previous.clear();
        previous.extend_from_slice(&self.covariance);
        for i in 0..n {
            for j in 0..=i {
                let v =
                    (1.0 - rate) * self.covariance[i * n + j] + rate * estimate[i * n + j] / den;
                self.covariance[i * n + j] = v;
                self.covariance[j * n + i] = v;
            }
        }
        match Self::factorise(&self.covariance, n, &mut self.factor) {
            Some(log_det) => {
                if keep_determinant {
                    let c = libm::exp((self.log_det - log_det) / n as f64);
                    self.covariance.iter_mut().for_each(|v| *v *= c);
                    let root = c.sqrt();
                    self.factor.iter_mut().for_each(|v| *v *= root);
                }
            }
            None => {
                self.covariance.copy_from_slice(previous);
                // The old Σ factorised before.
                let _ = Self::factorise(&self.covariance, n, &mut self.factor);
            }
        }
    }

    /// `Σ` from the quadratic model's last fit (its `work.shape`), if that
    /// factorises; from then on the model's success rule sizes it.
    pub(super) fn adopt_model_shape(&mut self) {
        let n = self.n;
        let Some(model) = self.model.as_mut() else {
            return;
        };
        let work = &mut model.work;
        work.factor.clear();
        work.factor.resize(n * n, 0.0);
        if Self::factorise(&work.shape, n, &mut work.factor).is_some() {
            self.covariance.copy_from_slice(&work.shape);
            self.factor.copy_from_slice(&work.factor);
            model.shaped = true;
        }
    }

    /// `L` of `Σ` in place (lower, row-major), its `log det Σ`; `None` if
    /// `Σ` is not positive definite.
    pub(super) fn factorise(covariance: &[f64], n: usize, factor: &mut [f64]) -> Option<f64> {
        let mut log_det = 0.0;
        for i in 0..n {
            for j in 0..=i {
                let mut sum = covariance[i * n + j];
                for k in 0..j {
                    sum -= factor[i * n + k] * factor[j * n + k];
                }
                if i == j {
                    if !(sum > 0.0 && sum.is_finite()) {
                        return None;
                    }
                    factor[i * n + i] = sum.sqrt();
                    log_det += libm::log(sum);
                } else {
                    factor[i * n + j] = sum / factor[j * n + j];
                }
            }
            for j in (i + 1)..n {
                factor[i * n + j] = 0.0;
            }
        }
        Some(log_det)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpointed_covariance_of_the_wrong_size_is_refused() {
        let good = Exploration::diagonal(&[1.0, 2.0]);
        let text = serde_json::to_string(&good).unwrap();
        let back: Exploration = serde_json::from_str(&text).unwrap();
        assert_eq!(back.covariance, good.covariance);
        let damaged = text.replace("\"n\":2", "\"n\":3");
        let err = serde_json::from_str::<Exploration>(&damaged).unwrap_err();
        assert!(err.to_string().contains("3 parameters holds 4"), "{err}");
        let overflow = text.replace("\"n\":2", &format!("\"n\":{}", usize::MAX));
        assert!(serde_json::from_str::<Exploration>(&overflow).is_err());
    }
}
