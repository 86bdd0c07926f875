//! From labelled samples to fixation, saccade, blink, pursuit and PSO intervals.

use super::label::{Label, Labelled};
use super::params::DEFAULT_SAMPLE_INTERVAL_NS;
use gazenav_data::{EventKind, EyeEvent};

/// The event being collected: one run of labelled samples.
#[derive(Debug, Clone, Copy)]
struct OpenEvent {
    /// Label of the run.
    label: Label,
    /// Run number ([`Labelled::run`]).
    run: u64,
    /// Time of the run's first sample, ns.
    start_ns: i64,
    /// Time of the run's latest sample, ns.
    last_ns: i64,
    /// Sum of the gaze pixels' x over the samples that have one.
    sum_x: f64,
    /// Sum of the gaze pixels' y over the samples that have one.
    sum_y: f64,
    /// Number of samples with a gaze pixel.
    n_px: u32,
}

/// Collects labelled samples into fixation, saccade and blink intervals (ids from 1 per kind;
/// a fixation's point is the mean of its samples). An event ends where the next run starts.
#[derive(Debug, Default)]
pub struct EventBuilder {
    cur: Option<OpenEvent>,
    last_dt: i64,
    ids: [u32; 5],
    events: Vec<EyeEvent>,
}

impl EventBuilder {
    /// Adds the next labelled sample.
    pub fn push(&mut self, l: &Labelled) {
        if let Some(c) = &mut self.cur {
            if c.run == l.run {
                if l.t_ns > c.last_ns {
                    self.last_dt = l.t_ns - c.last_ns;
                }
                c.last_ns = l.t_ns;
                if let Some((x, y)) = l.px {
                    c.sum_x += x;
                    c.sum_y += y;
                    c.n_px += 1;
                }
                return;
            }
            if l.t_ns > c.last_ns {
                self.last_dt = l.t_ns - c.last_ns;
            }
        }
        self.close(Some(l.t_ns));
        let (sum_x, sum_y, n_px) = l.px.map_or((0.0, 0.0, 0), |(x, y)| (x, y, 1));
        self.cur = Some(OpenEvent {
            label: l.label,
            run: l.run,
            start_ns: l.t_ns,
            last_ns: l.t_ns,
            sum_x,
            sum_y,
            n_px,
        });
    }

    fn close(&mut self, next_t: Option<i64>) {
        let Some(c) = self.cur.take() else {
            return;
        };
        let dt = if self.last_dt > 0 {
            self.last_dt
        } else {
            DEFAULT_SAMPLE_INTERVAL_NS
        };
        let end = next_t.map_or(c.last_ns + dt, |t| t.min(c.last_ns + 2 * dt));
        let (kind, slot) = match c.label {
            Label::Fixation => (EventKind::Fixation, 0),
            Label::Saccade => (EventKind::Saccade, 1),
            Label::Blink => (EventKind::Blink, 2),
            Label::Pursuit => (EventKind::Pursuit, 3),
            Label::Pso => (EventKind::Pso, 4),
            Label::Other => return,
        };
        self.ids[slot] += 1;
        let n = c.n_px as f64;
        let point = (kind == EventKind::Fixation && c.n_px > 0).then(|| (c.sum_x / n, c.sum_y / n));
        self.events.push(EyeEvent {
            kind,
            id: self.ids[slot],
            start_ns: c.start_ns,
            end_ns: end,
            point,
        });
    }

    /// The events, in order of start.
    pub fn finish(mut self) -> Vec<EyeEvent> {
        self.close(None);
        self.events
    }
}
