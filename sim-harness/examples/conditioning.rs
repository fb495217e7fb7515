//! The Hessian of the benchmark tasks' returns in the shape weights (the
//! parameters PoWER learns on them), by central differences of rollouts,
//! and its eigenvalues: how ill-conditioned the quadratic return is.
//!
//! `cargo run --release -p sim-harness --example conditioning`

use nalgebra::{DVector, SymmetricEigen};
use sim_harness::optimum::{benchmark_hessian, benchmark_optimum, benchmark_return};
use sim_harness::tasks::reach::Benchmark;

fn main() {
    for (name, task) in [
        ("reach", Benchmark::reach()),
        ("via-point", Benchmark::via_point()),
    ] {
        let n = usize::from(task.constants().kernels);
        let opt = benchmark_optimum(&task);
        let w: DVector<f64> = DVector::from_iterator(
            n,
            opt.params.dofs[0]
                .weights
                .iter()
                .take(n)
                .map(|&x| f64::from(x)),
        );
        let r0 = benchmark_return(&task, &w);
        let hess = benchmark_hessian(&task, &w, 20.0);
        // Curvature of the cost J = −R: A = −H, J(θ) = J* + ½ δᵀ A δ.
        let a = -hess;
        let eig = SymmetricEigen::new(a.clone());
        let mut ev: Vec<f64> = eig.eigenvalues.iter().copied().collect();
        ev.sort_by(|x, y| y.partial_cmp(x).unwrap());
        let zero = DVector::<f64>::zeros(n);
        let start = benchmark_return(&task, &zero);
        println!(
            "{name}: optimum {:.4} (rollout at the optimum {:.4}), start (θ = 0) {:.4}",
            opt.raw_return, r0, start
        );
        println!(
            "  weights at the optimum: {:?}",
            w.iter()
                .map(|x| (x * 10.0).round() / 10.0)
                .collect::<Vec<_>>()
        );
        println!(
            "  eigenvalues of −∇²R (largest first): {:?}",
            ev.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>()
        );
        println!(
            "  condition number {:.3e}, trace {:.3e}",
            ev[0] / ev[n - 1],
            ev.iter().sum::<f64>()
        );
        println!(
            "  diagonal of −∇²R: {:?}",
            (0..n)
                .map(|i| format!("{:.2e}", a[(i, i)]))
                .collect::<Vec<_>>()
        );
        // The start's excess per eigendirection: ½ λ_k (u_kᵀ δ)², δ = θ0 − θ*.
        let delta = -&w;
        let mut parts: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let u = eig.eigenvectors.column(k);
                let c = u.dot(&delta);
                (eig.eigenvalues[k], 0.5 * eig.eigenvalues[k] * c * c)
            })
            .collect();
        parts.sort_by(|x, y| y.0.partial_cmp(&x.0).unwrap());
        println!(
            "  start's excess per eigendirection (λ, ½λc²): {:?}",
            parts
                .iter()
                .map(|(l, e)| format!("{l:.2e}:{e:.3}"))
                .collect::<Vec<_>>()
        );
        // An isotropic draw of σ around the optimum costs ½ σ² tr(A) on average.
        for sigma in [1.0, 3.0, 10.0, 30.0] {
            println!("  σ = {sigma}: mean cost of an isotropic draw around θ* = {:.3} ({:.2} % of |R*|); 1 %-ball radius along the stiffest / softest axis {:.3} / {:.3}",
                0.5 * sigma * sigma * ev.iter().sum::<f64>(),
                50.0 * sigma * sigma * ev.iter().sum::<f64>() / opt.raw_return.abs(),
                (2.0 * 0.01 * opt.raw_return.abs() / ev[0]).sqrt(),
                (2.0 * 0.01 * opt.raw_return.abs() / ev[n - 1]).sqrt());
        }
    }
}
