//! Sample labels, and the sink through which the run stages emit labelled runs.

use crate::velocity::Point;

/// Label of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Label {
    /// Part of a fixation.
    Fixation,
    /// Part of a saccade.
    Saccade,
    /// Part of a blink (tracker flag, or a missing run of blink length).
    Blink,
    /// Part of a smooth pursuit (adaptive detector only).
    Pursuit,
    /// Part of a post-saccadic oscillation (adaptive detector only).
    Pso,
    /// Anything else: too-short runs, small shifts, missing or not-worn samples.
    Other,
}

impl Label {
    /// Name as written in label files.
    pub fn name(self) -> &'static str {
        match self {
            Label::Fixation => "fixation",
            Label::Saccade => "saccade",
            Label::Blink => "blink",
            Label::Pursuit => "pursuit",
            Label::Pso => "pso",
            Label::Other => "other",
        }
    }
}

/// One labelled sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Labelled {
    /// Timestamp of the sample, ns.
    pub t_ns: i64,
    /// What the sample is part of.
    pub label: Label,
    /// Gaze pixel, if the sample had one.
    pub px: Option<(f64, f64)>,
    /// Run number: consecutive samples with the same run form one event.
    pub run: u64,
}

/// Where the run stages send labelled runs; numbers the runs.
pub(super) struct Sink<'a> {
    /// Number of the last run started.
    pub(super) run: u64,
    /// Receives every labelled sample.
    pub(super) f: &'a mut dyn FnMut(Labelled),
}

impl Sink<'_> {
    /// Emits `pts` as one new run labelled `label`.
    pub(super) fn run(&mut self, pts: impl IntoIterator<Item = Point>, label: Label) {
        self.run += 1;
        for p in pts {
            (self.f)(Labelled {
                t_ns: p.t_ns,
                label,
                px: Some(p.px),
                run: self.run,
            });
        }
    }

    /// Emits one sample, starting a new run first if `new_run`.
    pub(super) fn one(&mut self, t_ns: i64, px: Option<(f64, f64)>, label: Label, new_run: bool) {
        if new_run {
            self.run += 1;
        }
        (self.f)(Labelled {
            t_ns,
            label,
            px,
            run: self.run,
        });
    }
}
