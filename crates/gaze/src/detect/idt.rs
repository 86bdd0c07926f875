//! I-DT run stage (Salvucci & Goldberg 2000): dispersion threshold.

use super::label::{Label, Sink};
use super::ms;
use super::params::Params;
use crate::velocity::Point;
use std::collections::VecDeque;

/// Running bounds of a window's directions.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    /// Smallest and largest horizontal angle, degrees.
    h: (f64, f64),
    /// Smallest and largest vertical angle, degrees.
    v: (f64, f64),
}

impl Bounds {
    fn of(p: &Point) -> Self {
        Bounds {
            h: (p.ang.h, p.ang.h),
            v: (p.ang.v, p.ang.v),
        }
    }
    fn with(mut self, p: &Point) -> Self {
        self.h = (self.h.0.min(p.ang.h), self.h.1.max(p.ang.h));
        self.v = (self.v.0.min(p.ang.v), self.v.1.max(p.ang.v));
        self
    }
    /// Salvucci & Goldberg's dispersion: (max x − min x) + (max y − min y).
    fn dispersion(&self) -> f64 {
        (self.h.1 - self.h.0) + (self.v.1 - self.v.0)
    }
}

/// I-DT run stage: a window of the minimum fixation duration whose dispersion is below the
/// threshold grows into a fixation until adding a sample breaks it.
#[derive(Debug, Default)]
pub(super) struct Idt {
    /// The window (or the fixation it grew into).
    win: VecDeque<Point>,
    /// Bounds of the fixation in progress, if the window is one.
    fix: Option<Bounds>,
    /// Samples between fixations.
    gap: Vec<Point>,
    /// Last sample of the previous fixation (where a saccade's amplitude is measured from).
    last_fix: Option<Point>,
}

impl Idt {
    /// Adds the next sample.
    pub(super) fn push(&mut self, p: &Params, pt: Point, sink: &mut Sink) {
        if let Some(b) = self.fix {
            let nb = b.with(&pt);
            if nb.dispersion() <= p.dispersion_threshold_deg {
                self.fix = Some(nb);
                self.win.push_back(pt);
                return;
            }
            self.last_fix = self.win.back().copied();
            sink.run(self.win.drain(..), Label::Fixation);
            self.fix = None;
        }
        self.win.push_back(pt);
        while self.win.len() >= 2 {
            let n = self.win.len();
            let dt = self.win[n - 1].t_ns - self.win[n - 2].t_ns;
            if ms(self.win[n - 1].t_ns - self.win[0].t_ns + dt) < p.min_fixation_ms {
                break;
            }
            let b = self
                .win
                .iter()
                .skip(1)
                .fold(Bounds::of(&self.win[0]), Bounds::with);
            if b.dispersion() <= p.dispersion_threshold_deg {
                self.fix = Some(b);
                let first = self.win[0];
                self.close_gap(p, first.t_ns, Some(first), sink);
                break;
            }
            let q = self.win.pop_front().unwrap();
            self.gap.push(q);
        }
    }

    /// Samples between fixations: a saccade if the shift is long and large enough.
    fn close_gap(&mut self, p: &Params, end: i64, next: Option<Point>, sink: &mut Sink) {
        let Some(first) = self.gap.first().copied() else {
            return;
        };
        let from = self.last_fix.unwrap_or(first);
        let to = next.unwrap_or(*self.gap.last().unwrap());
        let amp = from.ang.distance(&to.ang);
        let label =
            if ms(end - first.t_ns) >= p.min_saccade_ms && amp >= p.min_saccade_amplitude_deg {
                Label::Saccade
            } else {
                Label::Other
            };
        sink.run(self.gap.drain(..), label);
    }

    /// The segment ends at `end`: labels everything held.
    pub(super) fn end_segment(&mut self, p: &Params, end: i64, sink: &mut Sink) {
        if self.fix.take().is_some() {
            sink.run(self.win.drain(..), Label::Fixation);
        } else {
            self.gap.extend(self.win.drain(..));
            self.close_gap(p, end, None, sink);
        }
        self.last_fix = None;
    }
}
