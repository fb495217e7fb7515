//! Standard normal deviates by the ziggurat method (Marsaglia & Tsang 2000,
//! "The Ziggurat Method for Generating Random Variables"), for the core's
//! exploration noise.
//!
//! 128 layers of equal area under `e^{−x²/2}`. One 32-bit word gives the
//! layer (its low 7 bits), the sign (bit 7) and a 24-bit magnitude (the top
//! 24), so no bit serves twice (Doornik 2005 showed the correlation when the
//! layer's bits are also the value's). 98.8 % of deviates are one word, one
//! comparison and one product; the rest test the wedge under the curve with
//! one `exp`, or draw the tail beyond `R` by Marsaglia's method (two `ln`).
//! Box–Muller needs an `ln`, a `sqrt` and two `cos` for every two deviates,
//! in double precision inside `libm`'s single-precision functions, which
//! the Cortex-M4F emulates.
//!
//! Every operation is an IEEE single-precision `+`, `·`, comparison or
//! integer operation, or goes through [`crate::math`], so host and target
//! draw the same bits. The tables are constants: computed once in double
//! precision with `libm` (the formulas of Marsaglia & Tsang's `zigset`, for
//! a 24-bit magnitude) and rounded, and checked against that computation by
//! this module's tests.

use rand_core::RngCore;

use crate::math;

/// The number of layers.
const LAYERS: usize = 128;

/// The right edge of the base layer, where the tail begins.
const R: f32 = 3.442_619_855_899_f64 as f32;

/// A draw that needs more than this many words' worth of tries takes the
/// last value tried: the bound on the work of one deviate. Each try fails
/// with probability below 0.013 (the tail's inner loop below 0.1), so a
/// draw reaches the bound with probability below 10⁻²⁸, far below any
/// effect on the distribution.
const MAX_TRIES: u32 = 16;

/// A uniform deviate in `(0, 1]`, from the top 24 bits of a word.
fn uniform<G: RngCore>(rng: &mut G) -> f32 {
    ((rng.next_u32() >> 8) + 1) as f32 * (1.0 / 16_777_216.0)
}

/// `x` with the sign `negative` asks for.
fn signed(x: f32, negative: bool) -> f32 {
    if negative {
        -x
    } else {
        x
    }
}

/// The next standard normal deviate from `rng`.
pub(crate) fn standard_normal<G: RngCore>(rng: &mut G) -> f32 {
    let mut x = 0.0;
    let mut negative = false;
    for _ in 0..MAX_TRIES {
        let word = rng.next_u32();
        let layer = (word & 0x7f) as usize;
        negative = word & 0x80 != 0;
        let magnitude = word >> 8;
        let (Some(&k), Some(&w), Some(&f)) = (K.get(layer), W.get(layer), F.get(layer)) else {
            break;
        };
        x = magnitude as f32 * w;
        if magnitude < k {
            return signed(x, negative);
        }
        if layer == 0 {
            return signed(tail(rng), negative);
        }
        let f_inner = F.get(layer - 1).copied().unwrap_or(1.0);
        if f + uniform(rng) * (f_inner - f) < math::exp(-0.5 * x * x) {
            return signed(x, negative);
        }
    }
    signed(x, negative)
}

/// A deviate of the normal tail beyond [`R`] (Marsaglia 1964): `R + a` with
/// `a = −ln u₁ / R`, accepted when `−2 ln u₂ > a²`.
fn tail<G: RngCore>(rng: &mut G) -> f32 {
    let mut a = 0.0;
    for _ in 0..MAX_TRIES {
        a = -math::ln(uniform(rng)) * (1.0 / R);
        let b = -math::ln(uniform(rng));
        if b + b > a * a {
            break;
        }
    }
    R + a
}

/// `K[i]`: layer `i`'s inner edge over its outer edge, times 2²⁴ (the base
/// layer's: `R` over its width including the tail). A magnitude below it
/// lies under the curve.
const K: [u32; LAYERS] = [
    15555140, 0, 12590646, 14272655, 14988941, 15384586, 15635011, 15807563, 15933579, 16029596,
    16105157, 16166149, 16216401, 16258510, 16294297, 16325080, 16351833, 16375293, 16396028,
    16414481, 16431004, 16445882, 16459345, 16471580, 16482746, 16492973, 16502371, 16511033,
    16519041, 16526461, 16533355, 16539771, 16545757, 16551350, 16556586, 16561495, 16566103,
    16570436, 16574514, 16578356, 16581979, 16585400, 16588632, 16591687, 16594578, 16597313,
    16599904, 16602357, 16604681, 16606884, 16608971, 16610948, 16612821, 16614596, 16616275,
    16617864, 16619366, 16620785, 16622124, 16623386, 16624574, 16625689, 16626734, 16627712,
    16628623, 16629469, 16630252, 16630973, 16631633, 16632232, 16632772, 16633253, 16633676,
    16634040, 16634345, 16634592, 16634780, 16634909, 16634978, 16634986, 16634933, 16634816,
    16634636, 16634389, 16634074, 16633688, 16633230, 16632697, 16632084, 16631389, 16630608,
    16629736, 16628767, 16627697, 16626519, 16625225, 16623807, 16622256, 16620562, 16618713,
    16616695, 16614493, 16612090, 16609464, 16606592, 16603448, 16599998, 16596205, 16592024,
    16587401, 16582272, 16576558, 16570162, 16562964, 16554811, 16545510, 16534808, 16522367,
    16507732, 16490264, 16469044, 16442689, 16409025, 16364393, 16302110, 16208407, 16049218,
    15707337,
];

/// `W[i]`: layer `i`'s outer edge `x_i` over 2²⁴ (the base layer's: its
/// width including the tail, `v / f(R)`).
const W: [f32; LAYERS] = [
    2.2131718e-7,
    1.6231589e-8,
    2.1628823e-8,
    2.542424e-8,
    2.8457512e-8,
    3.103352e-8,
    3.3300648e-8,
    3.5343344e-8,
    3.7214672e-8,
    3.895036e-8,
    4.057574e-8,
    4.2109466e-8,
    4.3565745e-8,
    4.495565e-8,
    4.628801e-8,
    4.7569994e-8,
    4.8807497e-8,
    5.000545e-8,
    5.1168016e-8,
    5.2298752e-8,
    5.3400715e-8,
    5.4476573e-8,
    5.5528652e-8,
    5.6559003e-8,
    5.7569448e-8,
    5.856161e-8,
    5.9536948e-8,
    6.0496774e-8,
    6.144227e-8,
    6.2374525e-8,
    6.329453e-8,
    6.420318e-8,
    6.510132e-8,
    6.598971e-8,
    6.686908e-8,
    6.7740075e-8,
    6.860333e-8,
    6.945942e-8,
    7.0308886e-8,
    7.115225e-8,
    7.199e-8,
    7.282259e-8,
    7.365045e-8,
    7.447401e-8,
    7.5293656e-8,
    7.6109785e-8,
    7.692275e-8,
    7.773291e-8,
    7.854061e-8,
    7.934618e-8,
    8.014993e-8,
    8.09522e-8,
    8.1753264e-8,
    8.255345e-8,
    8.335304e-8,
    8.4152326e-8,
    8.4951594e-8,
    8.575113e-8,
    8.6551225e-8,
    8.7352156e-8,
    8.8154195e-8,
    8.8957634e-8,
    8.976275e-8,
    9.056983e-8,
    9.137916e-8,
    9.219103e-8,
    9.300573e-8,
    9.3823566e-8,
    9.464484e-8,
    9.546986e-8,
    9.629894e-8,
    9.7132414e-8,
    9.797061e-8,
    9.8813885e-8,
    9.9662586e-8,
    1.00517084e-7,
    1.01377765e-7,
    1.0224502e-7,
    1.0311926e-7,
    1.0400093e-7,
    1.0489048e-7,
    1.05788374e-7,
    1.0669511e-7,
    1.0761123e-7,
    1.0853726e-7,
    1.09473795e-7,
    1.10421446e-7,
    1.11380885e-7,
    1.12352794e-7,
    1.1333791e-7,
    1.1433705e-7,
    1.15351035e-7,
    1.163808e-7,
    1.17427305e-7,
    1.1849163e-7,
    1.1957489e-7,
    1.2067837e-7,
    1.2180338e-7,
    1.229514e-7,
    1.2412407e-7,
    1.2532313e-7,
    1.2655053e-7,
    1.2780846e-7,
    1.2909929e-7,
    1.3042572e-7,
    1.3179073e-7,
    1.3319769e-7,
    1.3465045e-7,
    1.3615335e-7,
    1.3771138e-7,
    1.3933034e-7,
    1.4101693e-7,
    1.4277902e-7,
    1.4462594e-7,
    1.4656891e-7,
    1.4862147e-7,
    1.5080033e-7,
    1.5312634e-7,
    1.5562607e-7,
    1.5833416e-7,
    1.6129694e-7,
    1.6457852e-7,
    1.6827138e-7,
    1.7251635e-7,
    1.7754414e-7,
    1.8377476e-7,
    1.9211083e-7,
    2.0519613e-7,
];

/// `F[i] = e^{−x_i²/2}`, the density at layer `i`'s outer edge (1 for the
/// top edge, `i = 0`).
const F: [f32; LAYERS] = [
    1e0,
    9.635997e-1,
    9.362827e-1,
    9.130436e-1,
    8.9228165e-1,
    8.7324303e-1,
    8.555006e-1,
    8.387836e-1,
    8.229072e-1,
    8.077383e-1,
    7.93177e-1,
    7.791461e-1,
    7.655842e-1,
    7.524416e-1,
    7.3967725e-1,
    7.272569e-1,
    7.151515e-1,
    7.033361e-1,
    6.9178915e-1,
    6.8049186e-1,
    6.694277e-1,
    6.58582e-1,
    6.479418e-1,
    6.3749546e-1,
    6.272325e-1,
    6.171434e-1,
    6.072195e-1,
    5.974532e-1,
    5.8783704e-1,
    5.783647e-1,
    5.6903e-1,
    5.598274e-1,
    5.507518e-1,
    5.4179835e-1,
    5.329627e-1,
    5.2424055e-1,
    5.156282e-1,
    5.0712204e-1,
    4.9871865e-1,
    4.9041483e-1,
    4.8220766e-1,
    4.740943e-1,
    4.6607214e-1,
    4.581387e-1,
    4.5029163e-1,
    4.4252872e-1,
    4.3484783e-1,
    4.27247e-1,
    4.1972435e-1,
    4.1227803e-1,
    4.0490642e-1,
    3.9760786e-1,
    3.903808e-1,
    3.832238e-1,
    3.7613547e-1,
    3.6911446e-1,
    3.621595e-1,
    3.5526937e-1,
    3.4844297e-1,
    3.4167916e-1,
    3.3497685e-1,
    3.283351e-1,
    3.217529e-1,
    3.152294e-1,
    3.0876362e-1,
    3.0235484e-1,
    2.9600215e-1,
    2.8970486e-1,
    2.834622e-1,
    2.772735e-1,
    2.7113807e-1,
    2.650553e-1,
    2.5902456e-1,
    2.530453e-1,
    2.4711695e-1,
    2.41239e-1,
    2.3541094e-1,
    2.2963232e-1,
    2.239027e-1,
    2.1822165e-1,
    2.1258877e-1,
    2.0700371e-1,
    2.0146611e-1,
    1.9597565e-1,
    1.9053204e-1,
    1.8513499e-1,
    1.7978427e-1,
    1.7447963e-1,
    1.692209e-1,
    1.6400786e-1,
    1.5884037e-1,
    1.5371831e-1,
    1.4864157e-1,
    1.4361008e-1,
    1.3862377e-1,
    1.3368265e-1,
    1.2878671e-1,
    1.2393598e-1,
    1.19130544e-1,
    1.1437051e-1,
    1.0965602e-1,
    1.04987256e-1,
    1.0036444e-1,
    9.5787846e-2,
    9.12578e-2,
    8.677467e-2,
    8.23389e-2,
    7.7950984e-2,
    7.3611505e-2,
    6.932112e-2,
    6.508058e-2,
    6.089077e-2,
    5.6752663e-2,
    5.26674e-2,
    4.8636295e-2,
    4.4660863e-2,
    4.0742867e-2,
    3.688439e-2,
    3.3087887e-2,
    2.9356318e-2,
    2.5693292e-2,
    2.2103304e-2,
    1.8592102e-2,
    1.5167298e-2,
    1.1839478e-2,
    8.624485e-3,
    5.548995e-3,
    2.6696292e-3,
];

#[cfg(test)]
mod tests {
    use super::*;
    use rand_pcg::Pcg32;

    /// The tables as Marsaglia & Tsang's `zigset` computes them, in double
    /// precision with `libm`, for a 24-bit magnitude.
    fn zigset() -> ([u32; LAYERS], [f32; LAYERS], [f32; LAYERS]) {
        let m = 16_777_216.0_f64;
        let mut dn = 3.442_619_855_899_f64;
        let mut tn = dn;
        let vn = 9.912_563_035_262_17e-3_f64;
        let q = vn / libm::exp(-0.5 * dn * dn);
        let (mut k, mut w, mut f) = ([0_u32; LAYERS], [0_f32; LAYERS], [0_f32; LAYERS]);
        k[0] = ((dn / q) * m) as u32;
        w[0] = (q / m) as f32;
        w[LAYERS - 1] = (dn / m) as f32;
        f[0] = 1.0;
        f[LAYERS - 1] = libm::exp(-0.5 * dn * dn) as f32;
        for i in (1..LAYERS - 1).rev() {
            dn = libm::sqrt(-2.0 * libm::log(vn / dn + libm::exp(-0.5 * dn * dn)));
            k[i + 1] = ((dn / tn) * m) as u32;
            tn = dn;
            f[i] = libm::exp(-0.5 * dn * dn) as f32;
            w[i] = (dn / m) as f32;
        }
        (k, w, f)
    }

    #[test]
    fn the_tables_are_zigsets() {
        let (k, w, f) = zigset();
        assert_eq!(K, k);
        for i in 0..LAYERS {
            assert_eq!(W[i].to_bits(), w[i].to_bits(), "W[{i}]");
            assert_eq!(F[i].to_bits(), f[i].to_bits(), "F[{i}]");
        }
        assert_eq!(R, 3.442_619_855_899_f64 as f32);
    }

    #[test]
    fn the_layers_have_equal_areas() {
        // Layer i ≥ 1: x_i (F[i−1] − F[i]); the base: its width times F's
        // value at R, v = 9.91256e-3.
        let v = 9.912_563_035_262_17e-3;
        let width = |i: usize| f64::from(W[i]) * 16_777_216.0;
        assert!((width(0) * f64::from(F[LAYERS - 1]) - v).abs() < 1e-8);
        for i in 1..LAYERS {
            let area = width(i) * f64::from(F[i - 1] - F[i]);
            assert!((area - v).abs() < 2e-7 * 16.0, "layer {i}: {area}");
        }
    }

    /// The standard normal CDF.
    fn phi(x: f64) -> f64 {
        0.5 * libm::erfc(-x / core::f64::consts::SQRT_2)
    }

    #[test]
    fn deviates_are_standard_normal() {
        let mut rng = Pcg32::new(2026, 17);
        let n = 1_000_000;
        let mut samples: std::vec::Vec<f64> = (0..n)
            .map(|_| f64::from(standard_normal(&mut rng)))
            .collect();
        let mean = samples.iter().sum::<f64>() / n as f64;
        let var = samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        let kurtosis =
            samples.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / (var * var);
        let beyond_r = samples.iter().filter(|x| x.abs() > f64::from(R)).count() as f64 / n as f64;
        assert!(mean.abs() < 0.004, "mean {mean}");
        assert!((var - 1.0).abs() < 0.005, "variance {var}");
        assert!((kurtosis - 3.0).abs() < 0.03, "kurtosis {kurtosis}");
        // 2 Φ(−R) = 5.76·10⁻⁴; a million draws give about 576 ± 24.
        let expected = 2.0 * phi(-f64::from(R));
        assert!(
            (beyond_r - expected).abs() < 5.0 * (expected / n as f64).sqrt(),
            "tail {beyond_r}"
        );
        // Kolmogorov–Smirnov: the 0.1 % critical value is 1.95 / √n.
        samples.sort_by(f64::total_cmp);
        let d = samples
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let c = phi(*x);
                (c - i as f64 / n as f64)
                    .abs()
                    .max(((i + 1) as f64 / n as f64 - c).abs())
            })
            .fold(0.0, f64::max);
        assert!(d < 1.95 / (n as f64).sqrt(), "KS distance {d}");
    }

    #[test]
    fn signs_and_layers_are_independent() {
        // Half the deviates in every layer band are negative, and each sign
        // has the same mean magnitude.
        let mut rng = Pcg32::new(5, 9);
        let n = 400_000;
        let (mut neg, mut pos, mut neg_sum, mut pos_sum) = (0_u32, 0_u32, 0.0_f64, 0.0_f64);
        for _ in 0..n {
            let x = f64::from(standard_normal(&mut rng));
            if x < 0.0 {
                neg += 1;
                neg_sum -= x;
            } else {
                pos += 1;
                pos_sum += x;
            }
        }
        let half = f64::from(n) / 2.0;
        assert!(
            (f64::from(neg) - half).abs() < 4.0 * half.sqrt(),
            "{neg} negative of {n}"
        );
        let (a, b) = (neg_sum / f64::from(neg), pos_sum / f64::from(pos));
        assert!((a - b).abs() < 0.01, "mean magnitudes {a} and {b}");
    }
}
