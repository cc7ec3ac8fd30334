//! Seeded random streams and netem's correlated generator `get_crandom`.
//!
//! Each kind of decision (delay, loss, duplicate, corrupt, reorder) draws from
//! its own ChaCha8 stream of the same seed, so switching one impairment on
//! does not change the pattern of another: `loss 1%` drops the same packets
//! with or without `delay 10ms 2ms`. (The kernel uses one generator for all.)
//! ChaCha8 is chosen because `rand_chacha` promises the same output on every
//! platform and release, and its 2^64 independent streams per seed are
//! exactly this split.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Stream ids of the decision kinds.
#[derive(Clone, Copy, Debug)]
pub(crate) enum StreamId {
    Delay = 1,
    Loss = 2,
    Duplicate = 3,
    Corrupt = 4,
    Reorder = 5,
}

/// One random stream with netem's correlation state (`struct crndstate`).
#[derive(Clone, Debug)]
pub(crate) struct Correlated {
    rng: ChaCha8Rng,
    /// The previous correlated output.
    last: u32,
    /// Correlation scaled to `u32` (0 = independent).
    rho: u32,
}

impl Correlated {
    /// Stream `id` of `seed` with correlation `rho`; like `init_crandom`, the
    /// first "previous value" is a random draw.
    pub(crate) fn new(seed: u64, id: StreamId, rho: u32) -> Correlated {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(id as u64);
        let last = rng.next_u32();
        Correlated { rng, last, rho }
    }

    /// An independent uniform `u32` (the kernel's `prandom_u32_state`).
    pub(crate) fn raw(&mut self) -> u32 {
        self.rng.next_u32()
    }

    /// A uniform draw in `0..n` by multiply-shift (`n` > 0).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        ((u128::from(self.raw()) * u128::from(n)) >> 32) as u64
    }

    /// The kernel's `get_crandom`: `(value * (2^32 - rho') + last * rho') >> 32`
    /// with `rho' = rho + 1`, a weighted mean of a fresh draw and the previous
    /// output. With `rho == 0` it is a fresh draw and `last` is left alone.
    ///
    /// As in netem this is not a correlated *uniform* variable: averaging pulls
    /// values towards the middle, so e.g. `loss 1% 25%` drops less than 1 %.
    pub(crate) fn next(&mut self) -> u32 {
        if self.rho == 0 {
            return self.raw();
        }
        let value = u64::from(self.raw());
        let rho = u64::from(self.rho) + 1;
        let answer = ((u128::from(value) * u128::from((1u64 << 32) - rho)
            + u128::from(self.last) * u128::from(rho))
            >> 32) as u32;
        self.last = answer;
        answer
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_different_ids_differ() {
        let mut a = Correlated::new(7, StreamId::Loss, 0);
        let mut b = Correlated::new(7, StreamId::Loss, 0);
        let mut c = Correlated::new(7, StreamId::Delay, 0);
        let va: Vec<u32> = (0..8).map(|_| a.next()).collect();
        let vb: Vec<u32> = (0..8).map(|_| b.next()).collect();
        let vc: Vec<u32> = (0..8).map(|_| c.next()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
    }

    #[test]
    fn full_correlation_repeats_the_previous_value() {
        // rho = u32::MAX: rho' = 2^32, the fresh value has weight 0.
        let mut s = Correlated::new(1, StreamId::Delay, u32::MAX);
        let first = s.last;
        for _ in 0..10 {
            assert_eq!(s.next(), first);
        }
    }

    #[test]
    fn correlation_makes_successive_values_close() {
        let n = 20_000;
        let lag1 = |rho: u32| {
            let mut s = Correlated::new(3, StreamId::Delay, rho);
            let v: Vec<f64> = (0..n).map(|_| f64::from(s.next())).collect();
            let m = v.iter().sum::<f64>() / n as f64;
            let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
            let cov = v.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>();
            cov / var
        };
        assert!(lag1(0).abs() < 0.03);
        let r = lag1((0.75 * f64::from(u32::MAX)) as u32);
        assert!((r - 0.75).abs() < 0.03, "lag-1 autocorrelation {r}");
    }
}
