//! Every eye-event kind per scenario, beside Table 1: counts, rates, durations and share of
//! time of fixations, saccades, PSOs, smooth pursuits and blinks. Table 1 keeps the paper's
//! fixation and saccade columns ([`crate::table1`]); this table adds the labels the adaptive
//! detector produces (PSO and pursuit are 0 where the events came from a detector without them,
//! e.g. the I-VT default for scene cameras or the simulator's and Neon's own events).

use crate::view::RecordingView;
use gazenav_data::EventKind;
use serde::Serialize;

/// The kinds reported, in table order.
pub const KINDS: [EventKind; 5] = [
    EventKind::Fixation,
    EventKind::Saccade,
    EventKind::Pso,
    EventKind::Pursuit,
    EventKind::Blink,
];

/// Statistics of one event kind in one row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KindStats {
    /// Event kind (`events.csv` name).
    pub kind: String,
    /// Number of events.
    pub count: usize,
    /// Events per second of recording time.
    pub rate_hz: f64,
    /// Mean duration, ms (NaN without events).
    pub mean_ms: f64,
    /// Median duration, ms (NaN without events).
    pub median_ms: f64,
    /// Share of the recording time inside events of this kind, %.
    pub time_pct: f64,
}

/// One row: a scenario or `total`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventRow {
    /// Scenario name or `total`.
    pub name: String,
    /// Recording time, minutes (span of the gaze samples, as Table 1).
    pub time_min: f64,
    /// One entry per kind of [`KINDS`].
    pub kinds: Vec<KindStats>,
}

#[derive(Default, Clone)]
struct Acc {
    time_s: f64,
    durations: [Vec<f64>; 5],
}

impl Acc {
    fn add(&mut self, o: &Acc) {
        self.time_s += o.time_s;
        for (a, b) in self.durations.iter_mut().zip(&o.durations) {
            a.extend(b);
        }
    }

    fn row(&self, name: &str) -> EventRow {
        let kinds = KINDS
            .iter()
            .zip(&self.durations)
            .map(|(k, d)| {
                let n = d.len();
                let total: f64 = d.iter().sum();
                let mut s = d.clone();
                s.sort_by(f64::total_cmp);
                let median = match n {
                    0 => f64::NAN,
                    _ if n % 2 == 1 => s[n / 2],
                    _ => 0.5 * (s[n / 2 - 1] + s[n / 2]),
                };
                let per_s = |x: f64| {
                    if self.time_s > 0.0 {
                        x / self.time_s
                    } else {
                        f64::NAN
                    }
                };
                KindStats {
                    kind: k.name().into(),
                    count: n,
                    rate_hz: per_s(n as f64),
                    mean_ms: if n > 0 { total / n as f64 } else { f64::NAN },
                    median_ms: median,
                    time_pct: 100.0 * per_s(total * 1e-3),
                }
            })
            .collect();
        EventRow {
            name: name.into(),
            time_min: self.time_s / 60.0,
            kinds,
        }
    }
}

fn recording(v: &RecordingView) -> Acc {
    let mut a = Acc {
        time_s: match (v.gaze.first(), v.gaze.last()) {
            (Some(f), Some(l)) => (l.t_ns - f.t_ns) as f64 * 1e-9,
            _ => 0.0,
        },
        ..Acc::default()
    };
    for e in &v.events {
        if let Some(i) = KINDS.iter().position(|k| *k == e.kind) {
            a.durations[i].push((e.end_ns - e.start_ns) as f64 * 1e-6);
        }
    }
    a
}

/// Rows: one per scenario present (in Table 1's order) and `total`.
pub fn event_stats(views: &[RecordingView]) -> Vec<EventRow> {
    let mut by: std::collections::BTreeMap<gazenav_data::Scenario, Acc> = Default::default();
    let mut total = Acc::default();
    for v in views {
        let a = recording(v);
        by.entry(v.rec.meta.scenario).or_default().add(&a);
        total.add(&a);
    }
    let mut rows: Vec<EventRow> = by.iter().map(|(s, a)| a.row(s.name())).collect();
    rows.push(total.row("total"));
    rows
}

fn f(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "–".into()
    }
}

/// Markdown: one line per scenario and kind (count, rate, mean and median duration, % of time).
pub fn markdown(rows: &[EventRow]) -> String {
    let mut s = String::from("| Scenario | Event | Count | Rate (Hz) | Mean (ms) | Median (ms) | Time (%) |\n|---|---|---:|---:|---:|---:|---:|\n");
    for r in rows {
        for k in &r.kinds {
            s += &format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                r.name,
                k.kind,
                k.count,
                f(k.rate_hz, 2),
                f(k.mean_ms, 0),
                f(k.median_ms, 0),
                f(k.time_pct, 1)
            );
        }
    }
    s
}

/// CSV: `name,time_min,kind,count,rate_hz,mean_ms,median_ms,time_pct` (empty = not available).
pub fn csv(rows: &[EventRow]) -> String {
    let mut s = String::from("name,time_min,kind,count,rate_hz,mean_ms,median_ms,time_pct\n");
    let c = |v: f64| {
        if v.is_finite() {
            format!("{v:.6}")
        } else {
            String::new()
        }
    };
    for r in rows {
        for k in &r.kinds {
            s += &format!(
                "{},{},{},{},{},{},{},{}\n",
                r.name,
                c(r.time_min),
                k.kind,
                k.count,
                c(k.rate_hz),
                c(k.mean_ms),
                c(k.median_ms),
                c(k.time_pct)
            );
        }
    }
    s
}

/// JSON `{"scenarios":[{"name","time_min","kinds":[{"kind","count","rate_hz","mean_ms",
/// "median_ms","time_pct"}]}]}` (NaN becomes null).
pub fn json(rows: &[EventRow]) -> serde_json::Value {
    serde_json::json!({ "scenarios": rows })
}
