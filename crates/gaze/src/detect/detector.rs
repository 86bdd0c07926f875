//! The streaming detector: exclusion, segmenting, differentiation and the I-VT or I-DT stage.

use super::batch::label_batch;
use super::idt::Idt;
use super::ivt::{Criterion, Ivt};
use super::label::{Label, Labelled, Sink};
use super::ms;
use super::noise::Noise;
use super::params::{Method, Params, DEFAULT_SAMPLE_INTERVAL_NS};
use super::segment::{Segmenter, Step};
use crate::angles::Projection;
use crate::headmotion::SceneFlow;
use crate::imu::HeadRotation;
use crate::samples::Sample;
use crate::velocity::{Differentiator, Point, Velocity};

/// The run stage of the chosen [`Method`]: turns differentiated samples into labelled runs.
#[derive(Debug)]
enum Stage {
    /// Velocity threshold.
    Ivt(Ivt),
    /// Dispersion threshold.
    Idt(Idt),
    /// The adaptive detector: every sample is held until the end ([`super::batch`]).
    Batch(Vec<Sample>),
}

impl Stage {
    fn new(params: &Params, noise: Option<Noise>) -> Self {
        match params.method {
            Method::Ivt => Stage::Ivt(Ivt::new(Criterion::new(params.threshold, noise))),
            Method::Idt => Stage::Idt(Idt::default()),
            Method::Remodnav | Method::RemodnavLarsson | Method::Auto => Stage::Batch(vec![]),
        }
    }

    /// Adds one differentiated sample. I-VT compensates its velocity for head motion when
    /// `head` holds the scene flow (and the projection it needs) and adds the head's rotation
    /// when `imu` holds it (gaze in world); I-DT ignores the velocity.
    fn push(
        &mut self,
        params: &Params,
        head: Option<(&SceneFlow, &Projection)>,
        imu: Option<&HeadRotation>,
        pt: Point,
        vel: Velocity,
        sink: &mut Sink,
    ) {
        match self {
            Stage::Ivt(ivt) => {
                let vel = head.map_or(vel, |(flow, proj)| flow.compensate(proj, &pt, vel));
                let vel = imu.map_or(vel, |h| h.compensate(&pt, vel));
                ivt.push(params, pt, vel, sink);
            }
            Stage::Idt(idt) => idt.push(params, pt, sink),
            Stage::Batch(_) => {}
        }
    }

    /// The segment ends at `end`.
    fn end_segment(&mut self, params: &Params, end: i64, sink: &mut Sink) {
        match self {
            Stage::Ivt(ivt) => ivt.end_segment(params, end, sink),
            Stage::Idt(idt) => idt.end_segment(params, end, sink),
            Stage::Batch(_) => {}
        }
    }
}

/// Streaming event detector: push samples in time order, then [`finish`](Self::finish).
pub struct Detector {
    params: Params,
    proj: Projection,
    diff: Differentiator,
    stage: Stage,
    seg: Segmenter,
    /// Times of the run of missing samples in progress (labelled when it ends).
    missing: Vec<i64>,
    /// Latest interval seen between a valid sample and the next sample, ns.
    last_dt: i64,
    /// Number of the last run emitted.
    run: u64,
    /// Label of the excluded run in progress, so consecutive blink samples form one event.
    excluded: Option<Label>,
    /// Scene flow for head-motion compensation (I-VT), if any.
    flow: Option<SceneFlow>,
    /// Head rotation from an IMU for gaze-in-world velocities (adaptive detector), if any.
    head: Option<HeadRotation>,
}

impl Detector {
    /// A detector with the given settings and pixel → angle projection; `noise` is the estimate
    /// an adaptive threshold needs ([`super::estimate_noise`]; ignored by a fixed threshold;
    /// without it an adaptive threshold falls back to 30 °/s).
    pub fn new(mut params: Params, proj: Projection, noise: Option<Noise>) -> Self {
        params.method = params.method.resolve(&proj);
        Detector {
            diff: Differentiator::new(params.half_window_ms),
            stage: Stage::new(&params, noise),
            seg: Segmenter::new(params.max_gap_ms),
            params,
            proj,
            missing: vec![],
            last_dt: DEFAULT_SAMPLE_INTERVAL_NS,
            run: 0,
            excluded: None,
            flow: None,
            head: None,
        }
    }

    /// Adds the head's rotation (from the IMU) to the eye-in-head movement, so that the detector
    /// classifies gaze-in-world movements ([`crate::imu`]): the I-VT thresholds gaze-in-world
    /// velocities (estimate its noise with the same rotation, [`super::estimate_noise_with`]),
    /// the adaptive detector works on the gaze-in-world trace. I-DT ignores it.
    pub fn with_head(mut self, head: HeadRotation) -> Self {
        self.head = Some(head);
        self
    }

    /// Compensates I-VT velocities for head motion with the recording's scene flow
    /// ([`SceneFlow`]); estimate the noise with the same flow ([`super::estimate_noise_flow`]).
    pub fn with_flow(mut self, flow: SceneFlow) -> Self {
        self.flow = Some(flow);
        self
    }

    /// Adds the next sample; labelled samples are passed to `out` in time order as soon as their
    /// label is final.
    pub fn push(&mut self, s: &Sample, out: &mut dyn FnMut(Labelled)) {
        if let Stage::Batch(buf) = &mut self.stage {
            buf.push(*s);
            return;
        }
        if let Some(l) = self.seg.last() {
            if s.t_ns > l {
                self.last_dt = s.t_ns - l;
            }
        }
        let step = self.seg.step(s);
        let valid = matches!(step, Step::Valid { .. });
        if s.point.is_some() || s.blink || !s.worn {
            self.flush_missing(s.t_ns, out);
        }
        if valid || (s.point.is_none() && s.worn && !s.blink) {
            self.excluded = None;
        }
        match step {
            Step::Valid { px, ended } => {
                if let Some(l) = ended {
                    self.end_segment(l + self.last_dt.min(s.t_ns - l), out);
                }
                let pt = Point {
                    t_ns: s.t_ns,
                    px,
                    ang: self.proj.angles(px.0, px.1),
                };
                let mut sink = Sink {
                    run: self.run,
                    f: out,
                };
                self.differentiate(Some(pt), &mut sink);
                self.run = sink.run;
            }
            Step::Excluded { ended } => {
                if let Some(l) = ended {
                    self.end_segment(s.t_ns.min(l + self.last_dt), out);
                }
                let mut sink = Sink {
                    run: self.run,
                    f: out,
                };
                if s.point.is_none() && s.worn && !s.blink {
                    self.missing.push(s.t_ns);
                } else {
                    let label = if s.blink { Label::Blink } else { Label::Other };
                    sink.one(s.t_ns, s.point, label, self.excluded != Some(label));
                    self.excluded = Some(label);
                }
                self.run = sink.run;
            }
        }
    }

    /// Passes `pt` (None: the end of the segment) through the differentiator into the stage.
    fn differentiate(&mut self, pt: Option<Point>, sink: &mut Sink) {
        let (params, stage) = (&self.params, &mut self.stage);
        let head = self.flow.as_ref().map(|f| (f, &self.proj));
        let imu = self.head.as_ref();
        let mut feed = |q: Point, v: Velocity| stage.push(params, head, imu, q, v, sink);
        match pt {
            Some(pt) => self.diff.push(pt, &mut feed),
            None => self.diff.end_segment(&mut feed),
        }
    }

    /// Missing samples: a run of blink length becomes a blink, others stay `other`.
    fn flush_missing(&mut self, next_t: i64, out: &mut dyn FnMut(Labelled)) {
        if self.missing.is_empty() {
            return;
        }
        let d = ms(next_t - self.missing[0]);
        let (lo, hi) = self.params.blink_missing_ms;
        let label = if d >= lo && d <= hi {
            Label::Blink
        } else {
            Label::Other
        };
        let mut sink = Sink {
            run: self.run,
            f: out,
        };
        for (i, t) in self.missing.drain(..).enumerate() {
            sink.one(t, None, label, i == 0);
        }
        self.run = sink.run;
    }

    /// The segment of valid samples ends at `end`: labels everything the stages hold.
    fn end_segment(&mut self, end: i64, out: &mut dyn FnMut(Labelled)) {
        let mut sink = Sink {
            run: self.run,
            f: out,
        };
        self.differentiate(None, &mut sink);
        self.stage.end_segment(&self.params, end, &mut sink);
        self.run = sink.run;
    }

    /// Ends the stream: labels every remaining sample.
    pub fn finish(mut self, out: &mut dyn FnMut(Labelled)) {
        if let Stage::Batch(buf) = &self.stage {
            label_batch(buf, &self.proj, &self.params, self.head.as_ref(), out);
            return;
        }
        if let Some(l) = self.seg.finish() {
            self.end_segment(l + self.last_dt, out);
        }
        let end = self.missing.last().map(|t| t + self.last_dt);
        if let Some(end) = end {
            self.flush_missing(end, out);
        }
    }
}
