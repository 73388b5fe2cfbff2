//! Progressive rendering: the frame in passes of growing sample counts, stopped at a pass
//! boundary by a target error or a time limit.
//!
//! A pass renders every pixel over a range of sample indices. The path tracer's samples
//! are the same as a plain render's, so a render stopped after a pass equals the plain render
//! of that many samples up to the f32 rounding of each pass's sums; the Whitted integrator
//! stratifies each pass's samples on their own grid, so a stopped render is still an
//! unbiased, stratified estimate. The stop decision is taken only at a pass boundary, from
//! the film, which holds the same bits whatever the ranks, threads or transport: a
//! `--target-error` render gives the same bytes everywhere, and a `--time-limit` render
//! stops at a pass that depends on the machine but is otherwise the same.

/// When a render stops. Without a target or a limit it renders all its samples in one pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StopRule {
    /// Stop at the first pass whose estimated relMSE is at most this.
    pub target_error: Option<f64>,
    /// Stop at the first pass boundary after this many seconds of rendering.
    pub time_limit: Option<f64>,
}

/// The first progressive pass, in samples per pixel: enough for a variance estimate.
pub const FIRST_PASS: u32 = 4;

impl StopRule {
    pub fn is_progressive(&self) -> bool {
        self.target_error.is_some() || self.time_limit.is_some()
    }

    /// The sample count at the end of each pass for a render of at most `spp` samples:
    /// `[spp]` for a plain render, else 4, 8, 16, ... doubling, and `spp` last.
    pub fn pass_ends(&self, spp: u32) -> Vec<u32> {
        if !self.is_progressive() || spp <= FIRST_PASS {
            return vec![spp];
        }
        let mut ends = Vec::new();
        let mut n = FIRST_PASS;
        while n < spp {
            ends.push(n);
            n = n.saturating_mul(2);
        }
        ends.push(spp);
        ends
    }

    /// What stops the render after a pass that reached `spp_done` of `spp` samples, with
    /// estimated relMSE `est` after `seconds` of rendering; `None` to go on.
    pub fn stop_after(&self, spp_done: u32, spp: u32, est: f64, seconds: f64) -> Option<Stopped> {
        if self.target_error.is_some_and(|t| spp_done >= 2 && est <= t) {
            Some(Stopped::TargetError)
        } else if spp_done >= spp {
            Some(Stopped::Samples)
        } else if self.time_limit.is_some_and(|t| seconds >= t) {
            Some(Stopped::TimeLimit)
        } else {
            None
        }
    }
}

/// What ended a render.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stopped {
    /// All the samples asked for are done.
    #[default]
    Samples,
    /// The estimated relMSE reached `--target-error`.
    TargetError,
    /// `--time-limit` passed.
    TimeLimit,
}

impl Stopped {
    pub fn name(self) -> &'static str {
        match self {
            Stopped::Samples => "samples",
            Stopped::TargetError => "target_error",
            Stopped::TimeLimit => "time_limit",
        }
    }
}

/// One finished pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PassRecord {
    /// Samples per pixel after the pass.
    pub spp: u32,
    /// Render seconds at its end.
    pub seconds: f64,
    /// Estimated relMSE of the film after it.
    pub est_rel_mse: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_renders_take_one_pass_and_progressive_ones_double() {
        assert_eq!(StopRule::default().pass_ends(100), vec![100]);
        let r = StopRule {
            target_error: Some(0.01),
            time_limit: None,
        };
        assert_eq!(r.pass_ends(100), vec![4, 8, 16, 32, 64, 100]);
        assert_eq!(r.pass_ends(64), vec![4, 8, 16, 32, 64]);
        assert_eq!(r.pass_ends(3), vec![3]);
        assert_eq!(r.pass_ends(u32::MAX).last(), Some(&u32::MAX));
    }

    #[test]
    fn the_first_condition_met_stops() {
        let r = StopRule {
            target_error: Some(0.01),
            time_limit: Some(10.0),
        };
        assert_eq!(r.stop_after(8, 64, 0.02, 1.0), None);
        assert_eq!(r.stop_after(8, 64, 0.01, 1.0), Some(Stopped::TargetError));
        assert_eq!(r.stop_after(8, 64, 0.02, 10.0), Some(Stopped::TimeLimit));
        assert_eq!(r.stop_after(64, 64, 0.02, 1.0), Some(Stopped::Samples));
        // One sample has no variance estimate: never "converged".
        assert_eq!(r.stop_after(1, 64, 0.0, 0.0), None);
    }
}
