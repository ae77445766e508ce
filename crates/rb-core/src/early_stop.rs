//! Ending a run before its last sample once its answer is known (both off by default, [`EarlyStop::default`]):
//!
//! - a reset budget: the run ends at the sample at which its window resets first exceed `resets` (a run that
//!   already fails a "no more than N resets" objective is not continued);
//! - a steady state: the window is cut into periods of `P` samples (period `b` covers
//!   `[w + floor(b P), w + floor((b + 1) P))`, `w` the window's first sample); the run ends at the end of the
//!   first period after which the last `m` periods each had the same number of resets and the window's peak
//!   `|r - y|` grew over them by at most `rtol` (`M_b <= (1 + rtol) M_(b-m)`, `M_b` the peak up to the end of
//!   period `b`). A quantized loop is never periodic to the sample (its per-period peak wanders with the
//!   quantization pattern, by tens of percent), so the test is on what the window reports, its peak, settling.
//!
//! A run that ended early says where ([`crate::closed_loop::Metrics::stopped_after`], the samples it ran); its
//! window metrics cover `[w, stopped_after)`. Nothing else of the run changes: up to its end it is the same run,
//! sample for sample, as without the stop.

use crate::error::{Error, Result};

/// Most periods the steady-state test compares.
pub const MAX_STEADY_PERIODS: usize = 64;

/// When a run may end before its last sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EarlyStop {
    /// The run ends at the sample at which its window resets first exceed this count (None: never).
    pub resets: Option<u64>,
    /// The run ends once its steady state repeats (None: never).
    pub steady: Option<Steady>,
}

/// The steady-state test of [`EarlyStop`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steady {
    /// The period in samples (`fs` over the reference's frequency; need not be whole), at least 2.
    pub period: f64,
    /// How many consecutive periods must repeat, in `2..=MAX_STEADY_PERIODS`.
    pub periods: usize,
    /// How much the window's peak `|r - y|` may grow over them (relative), in `[0, 1)`.
    pub rtol: f64,
}

impl EarlyStop {
    /// Checks the steady-state test's numbers.
    pub fn validate(&self) -> Result<()> {
        let Some(s) = self.steady else { return Ok(()) };
        if !(s.period.is_finite() && s.period >= 2.0) {
            return Err(Error::invalid("steady period", s.period, "must be a finite number of samples >= 2"));
        }
        if !(2..=MAX_STEADY_PERIODS).contains(&s.periods) {
            return Err(Error::invalid("steady periods", s.periods, format!("must be in 2..={MAX_STEADY_PERIODS}")));
        }
        if !(s.rtol.is_finite() && (0.0..1.0).contains(&s.rtol)) {
            return Err(Error::invalid("steady rtol", s.rtol, "must be in [0, 1)"));
        }
        Ok(())
    }
}

/// The steady-state test of one run: the window's peak at the end of, and the resets in, its last periods.
#[derive(Debug, Clone)]
pub(crate) struct SteadyLane {
    steady: Option<Steady>,
    window_start: usize,
    n_steps: usize,
    /// The current period's index.
    block: usize,
    /// The sample at which the current period ends (`usize::MAX`: no further test).
    next: usize,
    /// The window's resets before the current period.
    resets_before: f64,
    /// `(window peak at its end, resets in it)` of the last periods, a ring indexed by the period's index.
    history: [(f64, f64); MAX_STEADY_PERIODS + 1],
}

impl SteadyLane {
    /// The test of a run with window `[window_start, n_steps)`, none if `steady` is None.
    pub(crate) fn new(steady: Option<Steady>, window_start: usize, n_steps: usize) -> Self {
        let mut lane = SteadyLane {
            steady,
            window_start,
            n_steps,
            block: 0,
            next: usize::MAX,
            resets_before: 0.0,
            history: [(0.0, 0.0); MAX_STEADY_PERIODS + 1],
        };
        lane.next = lane.end_of(0);
        lane
    }

    /// The end of period `b` (`usize::MAX` where it is not before the run's last sample: the run ends there anyway).
    fn end_of(&self, b: usize) -> usize {
        let Some(s) = self.steady else { return usize::MAX };
        let end = self.window_start + ((b + 1) as f64 * s.period).floor() as usize;
        if end < self.n_steps { end } else { usize::MAX }
    }

    /// The sample at which the current period ends.
    #[inline(always)]
    pub(crate) fn next(&self) -> usize {
        self.next
    }

    /// Closes the current period with the window's `peak` of `|r - y|` and resets so far; true if the steady
    /// state holds (then no further period is tested).
    pub(crate) fn close(&mut self, peak: f64, resets: f64) -> bool {
        const RING: usize = MAX_STEADY_PERIODS + 1;
        let Some(s) = self.steady else { return false };
        self.history[self.block % RING] = (peak, resets - self.resets_before);
        self.resets_before = resets;
        self.block += 1;
        // the last `periods` periods and the one before them
        let repeats = self.block > s.periods && {
            let (b, m) = (self.block, s.periods);
            let same_resets = (b - m..b).all(|i| self.history[i % RING].1 == self.history[(b - 1) % RING].1);
            same_resets && peak <= (1.0 + s.rtol) * self.history[(b - m - 1) % RING].0
        };
        self.next = if repeats { usize::MAX } else { self.end_of(self.block) };
        repeats
    }

    /// No further test (the run ended).
    pub(crate) fn end(&mut self) {
        self.next = usize::MAX;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn steady(period: f64, periods: usize, rtol: f64) -> Steady {
        Steady { period, periods, rtol }
    }

    #[test]
    fn periods_end_at_the_floor_of_multiples_of_a_fractional_period() {
        let mut lane = SteadyLane::new(Some(steady(2.5, 3, 0.0)), 10, 100);
        let mut ends = vec![lane.next()];
        for _ in 0..3 {
            assert!(!lane.close(ends.len() as f64, 0.0));
            ends.push(lane.next());
        }
        assert_eq!(ends, [12, 15, 17, 20]);
    }

    #[test]
    fn holds_once_the_window_peak_grew_at_most_rtol_over_m_periods_of_equal_resets() {
        let mut lane = SteadyLane::new(Some(steady(10.0, 3, 0.01)), 0, 1000);
        // window peaks 1.0, 2.0, 2.0, 2.01, 2.015: 2.015 <= 1.01 x 2.0 three periods after the 2.0
        for peak in [1.0, 2.0, 2.0, 2.01] {
            assert!(!lane.close(peak, 0.0), "{peak}");
        }
        assert!(lane.close(2.015, 0.0));
        assert_eq!(lane.next(), usize::MAX);
        // growth beyond rtol over the last m periods: not yet
        let mut lane = SteadyLane::new(Some(steady(10.0, 3, 0.01)), 0, 1000);
        for peak in [1.0, 2.0, 2.0, 2.01, 2.03] {
            assert!(!lane.close(peak, 0.0), "{peak}");
        }
        assert!(!lane.close(2.03, 0.0));
        assert!(lane.close(2.03, 0.0));
    }

    #[test]
    fn different_reset_counts_never_repeat() {
        let mut lane = SteadyLane::new(Some(steady(10.0, 2, 0.5)), 0, 1000);
        let mut resets = 0.0;
        for k in 0..20 {
            resets += f64::from(k % 2); // 0, 1, 0, 1, ... resets per period
            assert!(!lane.close(1.0, resets));
        }
    }

    #[test]
    fn no_test_at_or_after_the_last_sample_and_none_without_steady() {
        let lane = SteadyLane::new(Some(steady(50.0, 2, 0.0)), 0, 50);
        assert_eq!(lane.next(), usize::MAX);
        let mut off = SteadyLane::new(None, 0, 1000);
        assert_eq!(off.next(), usize::MAX);
        assert!(!off.close(1.0, 0.0));
    }

    #[test]
    fn bad_numbers_are_named() {
        for (s, name) in [
            (Steady { period: 1.5, periods: 3, rtol: 0.0 }, "steady period"),
            (Steady { period: f64::NAN, periods: 3, rtol: 0.0 }, "steady period"),
            (Steady { period: 10.0, periods: 1, rtol: 0.0 }, "steady periods"),
            (Steady { period: 10.0, periods: MAX_STEADY_PERIODS + 1, rtol: 0.0 }, "steady periods"),
            (Steady { period: 10.0, periods: 3, rtol: 1.0 }, "steady rtol"),
        ] {
            let err = EarlyStop { resets: None, steady: Some(s) }.validate().unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
    }
}
