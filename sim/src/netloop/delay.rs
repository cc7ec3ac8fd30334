//! A fixed-capacity delay line `z^{-d}` for 3-axis samples. Samples before tick 0
//! read as zero. No allocation after construction.

/// Delay line of `d` ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayLine {
    buf: Vec<[f64; 3]>,
    head: usize,
}

impl DelayLine {
    /// A delay of `d` ticks, initially all zeros.
    pub fn new(d: usize) -> DelayLine {
        DelayLine {
            buf: vec![[0.0; 3]; d],
            head: 0,
        }
    }

    /// The delay in ticks.
    pub fn delay(&self) -> usize {
        self.buf.len()
    }

    /// Pushes `x[n]` and returns `x[n − d]` (for `d = 0`, `x[n]` itself).
    #[inline(always)]
    pub fn push(&mut self, x: [f64; 3]) -> [f64; 3] {
        if self.buf.is_empty() {
            return x;
        }
        let out = self.buf[self.head];
        self.buf[self.head] = x;
        self.head = (self.head + 1) % self.buf.len();
        out
    }

    /// The oldest stored sample, `x[n − d]` before this tick's [`push`](Self::push)
    /// (for `d = 0`, zeros).
    #[inline(always)]
    pub fn oldest(&self) -> [f64; 3] {
        self.buf.get(self.head).copied().unwrap_or([0.0; 3])
    }

    /// The stored samples, oldest first (the loop state, for probing).
    pub fn contents(&self) -> Vec<[f64; 3]> {
        let n = self.buf.len();
        (0..n).map(|i| self.buf[(self.head + i) % n]).collect()
    }

    /// Overwrites the stored samples, oldest first.
    pub fn set_contents(&mut self, v: &[[f64; 3]]) {
        self.buf.copy_from_slice(v);
        self.head = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_by_d() {
        let mut d = DelayLine::new(2);
        let outs: Vec<f64> = (1..=5).map(|i| d.push([i as f64, 0.0, 0.0])[0]).collect();
        assert_eq!(outs, vec![0.0, 0.0, 1.0, 2.0, 3.0]);
        let mut z = DelayLine::new(0);
        assert_eq!(z.push([7.0, 0.0, 0.0])[0], 7.0);
    }
}
