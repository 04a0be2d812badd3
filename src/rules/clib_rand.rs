//! The C library's `rand()` as glibc computes it (its TYPE_3 additive
//! generator), which CLIPS 6.30's `random` and `seed` call and which gives
//! every activation its place under the random strategy. CLIPS never seeds
//! it itself, so a program's "random" numbers are the same from run to run,
//! and the same here.

/// glibc's generator: srand(1) at start.
#[derive(Clone, Debug)]
pub struct ClibRand {
    state: [u32; 34],
    at: usize,
}

impl Default for ClibRand {
    fn default() -> Self {
        ClibRand::seeded(1)
    }
}

impl ClibRand {
    /// The generator after `srand(seed)`.
    pub fn seeded(seed: u32) -> ClibRand {
        let mut r = [0i64; 344];
        r[0] = i64::from(if seed == 0 { 1 } else { seed as i32 });
        for i in 1..31 {
            // 16807 * r mod (2^31 - 1), with C's remainder sign.
            r[i] = (16807 * r[i - 1]) % 2_147_483_647;
            if r[i] < 0 {
                r[i] += 2_147_483_647;
            }
        }
        let mut v: Vec<u32> = r[..31].iter().map(|&x| x as u32).collect();
        for i in 31..344 {
            let next = if i < 34 {
                v[i - 31]
            } else {
                v[i - 31].wrapping_add(v[i - 3])
            };
            v.push(next);
        }
        // Keep the last 34 values: the next needs those 31 and 3 back.
        let mut state = [0u32; 34];
        state.copy_from_slice(&v[344 - 34..]);
        ClibRand { state, at: 0 }
    }

    /// The next `rand()`: a number from 0 to 2^31 - 1.
    pub fn rand(&mut self) -> i32 {
        let n = self.state.len();
        let value =
            self.state[(self.at + n - 31) % n].wrapping_add(self.state[(self.at + n - 3) % n]);
        self.state[self.at] = value;
        self.at = (self.at + 1) % n;
        (value >> 1) as i32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first numbers of glibc's rand() after srand(1) and srand(42),
    /// as Python's ctypes reads them from libc on the build machine.
    #[test]
    fn the_sequence_is_glibcs() {
        let mut r = ClibRand::default();
        let first: Vec<i32> = (0..6).map(|_| r.rand()).collect();
        assert_eq!(
            first,
            [1804289383, 846930886, 1681692777, 1714636915, 1957747793, 424238335]
        );
        assert_eq!(ClibRand::seeded(42).rand(), 71876166);
    }
}
