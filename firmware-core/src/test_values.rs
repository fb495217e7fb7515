//! Values for the crate's unit tests: a seeded generator whose numbers have
//! both signs and magnitudes across several orders, so that a change in the
//! order of additions or multiplications shows in the bits.

/// A generator of values in `(−scale/2, scale/2)`, the scale drawn from
/// `scales` with each value; deterministic by `seed` (a linear congruential
/// generator, the same on every target).
pub(crate) fn wide_range(seed: u32, scales: [f32; 4]) -> impl FnMut() -> f32 {
    let mut state = seed;
    move || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let unit = (state >> 8) as f32 / (1u32 << 24) as f32;
        let scale = scales[(state & 3) as usize];
        (unit - 0.5) * scale
    }
}
