//! How ill-conditioned the benchmark returns are for eNAC's natural
//! gradient, and what that leaves of the start's excess cost after the
//! updates 1,000 rollouts allow.
//!
//! eNAC (Alg. 2.3) steps `θ ← θ + α F⁻¹ ∇R` with the Fisher information of
//! its per-tick exploration, `F = Σ_t φ(t) φ(t)ᵀ / σ²`, the learning rate
//! `α = c / σ²` (`docs/tuning.md`), so on the quadratic return
//! `R = R* − ½ δᵀ A δ` one update multiplies the error along each
//! eigenvector of `G⁻¹ A` (`G = Σ_t φ φᵀ`) by `1 − c λ`. A step is stable
//! for `c < 2 / λ_max`; the softest direction then shrinks by
//! `1 − c λ_min` an update. This prints `λ_max`, `λ_min`, their ratio, and,
//! for the tuned `c` and batch, the excess cost a noise-free run would keep
//! after `⌊1000 / batch⌋` updates from the unshaped start.
//!
//! `cargo run --release -p host-trainer --example natural_conditioning`

use host_trainer::learn::{tuning, Algorithm, ParamKindSet, ParamSpace};
use host_trainer::tasks::initial_policy;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use sim_harness::optimum::{benchmark_hessian, benchmark_optimum, benchmark_return};
use sim_harness::tasks::reach::Benchmark;
use sim_harness::TaskId;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for (id, task) in [
        (TaskId::Reach, Benchmark::reach()),
        (TaskId::ViaPoint, Benchmark::via_point()),
    ] {
        let n = usize::from(task.constants().kernels);
        let opt = benchmark_optimum(&task);
        let w = DVector::from_iterator(
            n,
            opt.params.dofs[0]
                .weights
                .iter()
                .take(n)
                .map(|&x| f64::from(x)),
        );
        let a = -benchmark_hessian(&task, &w, 20.0);
        let mut space = ParamSpace::new(&initial_policy(id)?, ParamKindSet::WEIGHTS)?;
        let features = space.action_features(task.ticks());
        let g = DMatrix::from_fn(n, n, |i, j| {
            features[i]
                .iter()
                .zip(&features[j])
                .map(|(x, y)| x * y)
                .sum::<f64>()
        });
        // G⁻¹A's eigenvalues are those of the symmetric G^{-1/2} A G^{-1/2}.
        let ge = SymmetricEigen::new(g.clone());
        let inv_sqrt = &ge.eigenvectors
            * DMatrix::from_diagonal(&ge.eigenvalues.map(|v| 1.0 / v.sqrt()))
            * ge.eigenvectors.transpose();
        let m = &inv_sqrt * &a * &inv_sqrt;
        let me = SymmetricEigen::new(m.clone());
        let mut lambda: Vec<f64> = me.eigenvalues.iter().copied().collect();
        lambda.sort_by(|x, y| y.total_cmp(x));
        let (max, min) = (lambda[0], lambda[n - 1]);
        let settings = tuning::settings(id, Algorithm::Enac, n);
        let c = settings.learning_rate * settings.sigma * settings.sigma;
        let updates = 1000 / settings.batch;
        // A noise-free run from θ = 0: the error in G^{1/2} coordinates,
        // v = G^{1/2} δ, shrinks by (1 − c λ_k) along each eigenvector.
        let g_sqrt = &ge.eigenvectors
            * DMatrix::from_diagonal(&ge.eigenvalues.map(f64::sqrt))
            * ge.eigenvectors.transpose();
        let v0 = &g_sqrt * (-&w);
        let excess_after = |c: f64, updates: usize| {
            (0..n)
                .map(|k| {
                    let u = me.eigenvectors.column(k);
                    let shrink = (1.0 - c * me.eigenvalues[k]).powi(updates as i32);
                    let coeff = u.dot(&v0) * shrink;
                    0.5 * me.eigenvalues[k] * coeff * coeff
                })
                .sum::<f64>()
        };
        let excess = excess_after(c, updates);
        // The best any stable rate gives with the fewest rollouts an update
        // eNAC's regression can fit (N + 1, the constant column's).
        let most = 1000 / (n + 1);
        let (best_c, best) = (1..1000)
            .map(|i| 2.0 / max * f64::from(i) / 1000.0)
            .map(|c| (c, excess_after(c, most)))
            .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        let start = benchmark_return(&task, &DVector::zeros(n));
        println!(
            "{id}: eigenvalues of G⁻¹A from {max:.3e} to {min:.3e}, ratio {:.3e}; stable for c < {:.3}",
            max / min,
            2.0 / max
        );
        println!(
            "  tuned c = {c:.3}, batch {}: {updates} updates in 1,000 rollouts; the softest direction keeps {:.3} of its error an update, {:.3e} after them",
            settings.batch,
            1.0 - c * min,
            (1.0 - c * min).powi(updates as i32)
        );
        println!(
            "  noise-free from the start ({start:.2}): excess cost {excess:.2} above the optimum {:.4} after {updates} updates ({:.1} %)",
            opt.raw_return,
            100.0 * excess / opt.raw_return.abs()
        );
        println!(
            "  the best of any stable c (c = {best_c:.3}) with batch {} ({most} updates), noise-free: excess {best:.2} ({:.1} %)",
            n + 1,
            100.0 * best / opt.raw_return.abs()
        );
        // How many updates at that rate bring the excess within 5 % of |R*|.
        let within = (1..100_000)
            .find(|&k| excess_after(best_c, k) <= 0.05 * opt.raw_return.abs())
            .map_or("more than 100,000".to_string(), |k| {
                format!("{k} ({} rollouts at batch {})", k * (n + 1), n + 1)
            });
        println!("  updates to come within 5 % of the optimum, noise-free: {within}");
    }
    Ok(())
}
