//! Random numbers for sea states and for sweeps' samples: SplitMix64 (G. L. Steele, D. Lea, C. H. Flood, "Fast
//! splittable pseudorandom number generators", OOPSLA 2014; the constants of Java's
//! `SplittableRandom` and of S. Vigna's `splitmix64.c`), written out here so that a seed gives
//! the same numbers for ever: a crate's generator may change its sequence with a version
//! (`rand`'s `StdRng` documents that it does), which would silently change the sea state a
//! model's `seed` names, or the cases of an old plan and refuse its resumption.
//!
//! SplitMix64 passes BigCrush, needs 8 bytes of state, and is what xoshiro's authors advise
//! for seeding; for a Latin hypercube of a few thousand samples or the phases of a sea
//! state its quality is far beyond what matters.

/// The SplitMix64 generator.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A number uniform in [0, 1): the top 53 bits over 2⁵³ (every value a multiple of
    /// 2⁻⁵³).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// An index uniform in 0..n (`n ≥ 1`), by Lemire's multiply-shift with rejection, so that
    /// no index is favoured.
    pub fn below(&mut self, n: usize) -> usize {
        let n = n as u64;
        let threshold = n.wrapping_neg() % n;
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n);
            if (m as u64) >= threshold {
                return (m >> 64) as usize;
            }
        }
    }

    /// Shuffles `items` in place (Fisher–Yates, from the end).
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.below(i + 1);
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference sequence of `splitmix64.c` from seed 1234567 (the values published with
    /// it and with Java's `SplittableRandom`): the generator must never drift from it.
    #[test]
    fn the_sequence_is_splitmix64s() {
        let mut g = SplitMix64::new(1234567);
        let first: Vec<u64> = (0..5).map(|_| g.next_u64()).collect();
        assert_eq!(
            first,
            [
                6457827717110365317,
                3203168211198807973,
                9817491932198370423,
                4593380528125082431,
                16408922859458223821
            ]
        );
    }

    #[test]
    fn uniforms_and_indices_stay_in_range() {
        let mut g = SplitMix64::new(7);
        for _ in 0..10_000 {
            let u = g.uniform();
            assert!((0.0..1.0).contains(&u));
            assert!(g.below(3) < 3);
        }
        let mut items: Vec<usize> = (0..50).collect();
        g.shuffle(&mut items);
        let mut sorted = items.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..50).collect::<Vec<_>>());
        assert_ne!(items, sorted);
    }
}
