//! The kernels' exponential against `exp` in `f64`, over every `f32` in its
//! range `[0, 40]` (about 1.1 · 10⁹ values, split over the machine's cores).

use firmware_core::kernel_exp::{exp_neg, MAX_ARGUMENT, MAX_RELATIVE_ERROR};

#[test]
fn every_f32_in_the_range_is_within_the_documented_error() {
    // The kernel exponential is the same code whichever math backend is
    // built; once per test command is enough.
    if cfg!(feature = "micromath") {
        return;
    }
    let last = MAX_ARGUMENT.to_bits();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let chunk = last / threads as u32 + 1;
    let worst = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads as u32)
            .map(|k| {
                s.spawn(move || {
                    let (lo, hi) = (k * chunk, ((k + 1) * chunk).min(last + 1));
                    let mut worst = (0.0f64, 0.0f32);
                    for bits in lo..hi {
                        let x = f32::from_bits(bits);
                        let exact = (-f64::from(x)).exp();
                        let rel = ((f64::from(exp_neg(x)) - exact) / exact).abs();
                        if rel > worst.0 {
                            worst = (rel, x);
                        }
                    }
                    worst
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a worker finished"))
            .fold((0.0f64, 0.0f32), |a, b| if b.0 > a.0 { b } else { a })
    });
    println!(
        "largest relative error {:.3e} at x = {} over every f32 in [0, {MAX_ARGUMENT}]",
        worst.0, worst.1
    );
    assert!(
        worst.0 <= MAX_RELATIVE_ERROR,
        "relative error {:e} at x = {} exceeds {MAX_RELATIVE_ERROR:e}",
        worst.0,
        worst.1
    );
}
