//! Value parsers for options with numbers: every number given on the command line is
//! finite and inside a stated range, or the command stops with exit 2 before any work,
//! naming the option (clap adds the option's name to the message).
//!
//! Also the conventions every stage shares: `--format` and the firing limit.

/// What a stage writes: its JSON document, or text for people. JSON is every stage's
/// default, so that one stage's output is the next one's input without options.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Json,
    Text,
}

/// The default `--max-firings` of every command that runs rules: a guard against a
/// program that never stops, far above what a task plan or any of the CLIPS examples
/// needs. One default for all, so that a knowledge base that runs under `rules` also
/// runs under `taskplan --rules`.
pub const DEFAULT_MAX_FIRINGS: u64 = 50_000_000;

/// A finite number in `[lo, hi]`.
///
/// # Errors
/// Not a number, NaN or infinite, or outside the range.
pub fn float_in(s: &str, lo: f64, hi: f64) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{s:?} is not a finite number"));
    }
    if !(lo..=hi).contains(&v) {
        return Err(format!("{v} is outside [{lo}, {hi}]"));
    }
    Ok(v)
}

/// A whole number in `[lo, hi]`.
///
/// # Errors
/// Not a whole number, or outside the range.
pub fn count_in(s: &str, lo: u64, hi: u64) -> Result<usize, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number"))?;
    if !(lo..=hi).contains(&v) {
        return Err(format!("{v} is outside {lo} to {hi}"));
    }
    usize::try_from(v).map_err(|_| format!("{v} is too large"))
}

/// A whole number in `[lo, hi]`, as u64.
///
/// # Errors
/// As [`count_in`].
pub fn u64_in(s: &str, lo: u64, hi: u64) -> Result<u64, String> {
    count_in(s, lo, hi).map(|v| v as u64)
}

/// The most worker threads asked for: four per core. More only adds stacks and
/// scheduling (the work is CPU-bound), and a huge count would start that many threads.
pub fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

/// `--threads`: 0 (one per core) up to [`max_threads`].
///
/// # Errors
/// Not a whole number, or more than [`max_threads`].
pub fn threads(s: &str) -> Result<usize, String> {
    let max = max_threads();
    count_in(s, 0, max as u64).map_err(|e| {
        format!(
            "{e}; this machine has {} core(s), and asmplan starts at most four threads per core",
            max / 4
        )
    })
}

/// A score threshold, in 1000 × NCC.
///
/// # Errors
/// As [`float_in`] over `[-1000, 1000]`.
pub fn score(s: &str) -> Result<f64, String> {
    float_in(s, -1000.0, 1000.0)
}

/// A probability.
///
/// # Errors
/// As [`float_in`] over `[0, 1]`.
pub fn probability(s: &str) -> Result<f64, String> {
    float_in(s, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_outside_their_range_or_not_finite_are_refused() {
        for bad in ["NaN", "inf", "-inf", "1e308", "x", "", "-0.1"] {
            assert!(float_in(bad, 0.0, 1.0).is_err(), "{bad}");
        }
        assert_eq!(float_in(" 0.5 ", 0.0, 1.0), Ok(0.5));
        assert!(count_in("18446744073709551615", 0, 100).is_err());
        assert!(count_in("-1", 0, 100).is_err());
        assert_eq!(count_in("100", 0, 100), Ok(100));
        assert!(threads("100000").is_err());
        assert_eq!(threads("0"), Ok(0));
    }
}
