//! CLEAR-MOT and identity metrics, computed as py-motmetrics computes them.
//!
//! [`MotAccumulator::update`] follows `MOTAccumulator.update` (motmetrics/mot.py) frame by frame:
//! 1. every ground-truth object that was paired with a hypothesis before keeps that hypothesis if
//!    it is still present and within the distance threshold (a `MATCH`);
//! 2. the remaining objects and hypotheses are paired by minimum-cost assignment on the distances
//!    (invalid pairs excluded, see [`assign_with_missing`]); a pair whose object was last paired
//!    with a different hypothesis is a `SWITCH` (py-motmetrics' default `max_switch_time = ∞`),
//!    otherwise a `MATCH`;
//! 3. unpaired objects are misses (`FN`), unpaired hypotheses false positives (`FP`).
//!
//! Summary metrics, as `motmetrics.metrics`:
//! - MOTA = 1 − (FN + IDSW + FP) / #objects;
//! - MOTP = Σ distance over MATCH and SWITCH events / #detections (with IoU distance this is the
//!   mean of 1 − IoU over matched pairs: lower is better, unlike the devkit's MOTP in percent);
//! - IDF1, IDP, IDR from the global identity assignment: objects and hypotheses are paired one to
//!   one for the whole sequence so that IDTP, the number of frames in which a paired object and
//!   hypothesis are within the threshold, is largest (py-motmetrics solves this as a min-cost
//!   assignment of IDFP + IDFN, which is the same optimum); IDF1 = 2·IDTP / (#objects +
//!   #predictions);
//! - MT / PT / ML: objects tracked in ≥ 80 %, 20–80 %, < 20 % of the frames they appear in;
//! - FM: the number of times a tracked object's track is interrupted by misses and resumed.

use std::collections::HashMap;

use serde::Serialize;

use crate::assignment::{assign_with_missing, linear_sum_assignment, CostMatrix};
use crate::bbox::iou;
use crate::mot::MotRow;

/// Per-object running state.
#[derive(Debug, Default, Clone)]
struct ObjState {
    /// Frames the object is present in.
    frames: u64,
    /// Frames it was matched (MATCH or SWITCH).
    tracked: u64,
    /// Whether its previous event was a MISS.
    last_was_miss: bool,
    /// Number of interrupted-and-resumed tracks.
    frags: u64,
}

/// Accumulates per-frame events like py-motmetrics' `MOTAccumulator`, keeping only counts.
#[derive(Debug, Default, Clone)]
pub struct MotAccumulator {
    /// Object → hypothesis it was last paired with (`self.m`).
    m: HashMap<i64, i64>,
    /// Frame of the object's last match (`self.last_match`).
    last_match: HashMap<i64, u64>,
    last_frame: Option<u64>,
    /// When true, step 1 only carries forward pairs matched in the previous update (newer
    /// py-motmetrics); the default false is the classic rule (any earlier pairing).
    carry_only_from_previous_frame: bool,
    objs: HashMap<i64, ObjState>,
    hyp_frames: HashMap<i64, u64>,
    /// (object, hypothesis) → frames in which they are within the threshold (RAW events).
    pair_tp: HashMap<(i64, i64), u64>,
    num_frames: u64,
    num_objects: u64,
    num_predictions: u64,
    num_matches: u64,
    num_switches: u64,
    num_misses: u64,
    num_false_positives: u64,
    dist_sum: f64,
}

impl MotAccumulator {
    /// An empty accumulator with py-motmetrics' default rules.
    pub fn new() -> Self {
        Self::default()
    }

    /// Variant of step 1 in recent py-motmetrics releases: an earlier pairing is only carried
    /// forward if it was matched in the immediately preceding update.
    pub fn with_carry_only_from_previous_frame(mut self, on: bool) -> Self {
        self.carry_only_from_previous_frame = on;
        self
    }

    /// Adds one frame. `dists[i][j]` (row-major, `oids.len() × hids.len()`) is the distance of
    /// object `i` to hypothesis `j`; NaN marks pairs that may not be matched. Frames must be
    /// added in increasing order, each once, and ids must be unique within a frame.
    #[allow(clippy::needless_range_loop)] // (i, j) index the matrix and the masks alike
    pub fn update(&mut self, frame: u64, oids: &[i64], hids: &[i64], dists: &CostMatrix) {
        assert_eq!(
            (dists.rows, dists.cols),
            (oids.len(), hids.len()),
            "distance matrix shape"
        );
        self.num_frames += 1;
        self.num_objects += oids.len() as u64;
        self.num_predictions += hids.len() as u64;
        // RAW events: presence counts and within-threshold pair counts for the identity metrics.
        for &o in oids {
            self.objs.entry(o).or_default().frames += 1;
        }
        for &h in hids {
            *self.hyp_frames.entry(h).or_default() += 1;
        }
        for (i, &o) in oids.iter().enumerate() {
            for (j, &h) in hids.iter().enumerate() {
                if dists.get(i, j).is_finite() {
                    *self.pair_tp.entry((o, h)).or_default() += 1;
                }
            }
        }

        let mut o_done = vec![false; oids.len()];
        let mut h_done = vec![false; hids.len()];
        let mut matched: Vec<(usize, f64)> = Vec::new();
        if !oids.is_empty() && !hids.is_empty() {
            // 1. Carry forward established pairs.
            for (i, o) in oids.iter().enumerate() {
                let Some(&hprev) = self.m.get(o) else {
                    continue;
                };
                if self.carry_only_from_previous_frame
                    && (self.last_frame.is_none()
                        || self.last_match.get(o).copied() != self.last_frame)
                {
                    continue;
                }
                let Some(j) = (0..hids.len()).find(|&j| !h_done[j] && hids[j] == hprev) else {
                    continue;
                };
                let d = dists.get(i, j);
                if d.is_finite() {
                    o_done[i] = true;
                    h_done[j] = true;
                    self.num_matches += 1;
                    self.dist_sum += d;
                    self.last_match.insert(*o, frame);
                    matched.push((i, d));
                }
            }
            // 2. Optimal assignment on the rest.
            let mut rest = dists.clone();
            for i in 0..oids.len() {
                for j in 0..hids.len() {
                    if o_done[i] || h_done[j] {
                        rest.set(i, j, f64::NAN);
                    }
                }
            }
            for (i, j) in assign_with_missing(&rest) {
                let d = rest.get(i, j);
                let (o, h) = (oids[i], hids[j]);
                let is_switch = matches!(self.m.get(&o), Some(&prev) if prev != h);
                if is_switch {
                    self.num_switches += 1;
                } else {
                    self.num_matches += 1;
                }
                self.dist_sum += d;
                self.last_match.insert(o, frame);
                o_done[i] = true;
                h_done[j] = true;
                self.m.insert(o, h);
                matched.push((i, d));
            }
        }
        // 3./4. Misses and false positives.
        for (i, &o) in oids.iter().enumerate() {
            let st = self.objs.get_mut(&o).unwrap();
            if o_done[i] {
                if st.last_was_miss && st.tracked > 0 {
                    st.frags += 1;
                }
                st.tracked += 1;
                st.last_was_miss = false;
            } else {
                self.num_misses += 1;
                st.last_was_miss = true;
            }
        }
        self.num_false_positives += h_done.iter().filter(|&&d| !d).count() as u64;
        self.last_frame = Some(frame);
    }

    /// Computes the summary metrics.
    pub fn summary(&self) -> MotSummary {
        let num_detections = self.num_matches + self.num_switches;
        let q = |a: f64, b: f64| if b == 0.0 { f64::NAN } else { a / b };
        // Global identity assignment: maximise Σ IDTP over one-to-one object–hypothesis pairs.
        let mut oids: Vec<i64> = self.objs.keys().copied().collect();
        let mut hids: Vec<i64> = self.hyp_frames.keys().copied().collect();
        oids.sort_unstable();
        hids.sort_unstable();
        let oidx: HashMap<i64, usize> = oids.iter().enumerate().map(|(i, &o)| (o, i)).collect();
        let hidx: HashMap<i64, usize> = hids.iter().enumerate().map(|(j, &h)| (h, j)).collect();
        let mut neg_tp = CostMatrix::filled(oids.len(), hids.len(), 0.0);
        for (&(o, h), &c) in &self.pair_tp {
            neg_tp.set(oidx[&o], hidx[&h], -(c as f64));
        }
        let idtp: f64 = linear_sum_assignment(&neg_tp)
            .expect("finite matrix")
            .into_iter()
            .map(|(i, j)| -neg_tp.get(i, j))
            .sum();
        let n_obj = self.num_objects as f64;
        let n_pred = self.num_predictions as f64;
        let idfn = n_obj - idtp;
        let idfp = n_pred - idtp;
        let (mut mt, mut pt, mut ml, mut fm) = (0, 0, 0, 0);
        for st in self.objs.values() {
            let ratio = st.tracked as f64 / st.frames as f64;
            if ratio >= 0.8 {
                mt += 1;
            } else if ratio >= 0.2 {
                pt += 1;
            } else {
                ml += 1;
            }
            fm += st.frags;
        }
        MotSummary {
            num_frames: self.num_frames,
            num_objects: self.num_objects,
            num_predictions: self.num_predictions,
            num_unique_objects: self.objs.len() as u64,
            num_matches: self.num_matches,
            num_switches: self.num_switches,
            num_false_positives: self.num_false_positives,
            num_misses: self.num_misses,
            num_detections,
            mostly_tracked: mt,
            partially_tracked: pt,
            mostly_lost: ml,
            num_fragmentations: fm,
            mota: 1.0
                - q(
                    (self.num_misses + self.num_switches + self.num_false_positives) as f64,
                    n_obj,
                ),
            motp: q(self.dist_sum, num_detections as f64),
            recall: q(num_detections as f64, n_obj),
            precision: q(
                num_detections as f64,
                (num_detections + self.num_false_positives) as f64,
            ),
            idtp,
            idfp,
            idfn,
            idp: q(idtp, idtp + idfp),
            idr: q(idtp, idtp + idfn),
            idf1: q(2.0 * idtp, n_obj + n_pred),
        }
    }
}

/// py-motmetrics' summary metrics for one sequence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotSummary {
    /// Frames evaluated (union of ground-truth and hypothesis frames).
    pub num_frames: u64,
    /// Ground-truth boxes (object-frames).
    pub num_objects: u64,
    /// Hypothesis boxes.
    pub num_predictions: u64,
    /// Distinct ground-truth ids ("GT").
    pub num_unique_objects: u64,
    /// MATCH events.
    pub num_matches: u64,
    /// ID switches ("IDs").
    pub num_switches: u64,
    /// False positives.
    pub num_false_positives: u64,
    /// Misses (false negatives).
    pub num_misses: u64,
    /// MATCH + SWITCH.
    pub num_detections: u64,
    /// "MT".
    pub mostly_tracked: u64,
    /// "PT".
    pub partially_tracked: u64,
    /// "ML".
    pub mostly_lost: u64,
    /// "FM".
    pub num_fragmentations: u64,
    /// Multiple object tracking accuracy.
    pub mota: f64,
    /// Mean distance of matched pairs (1 − IoU for IoU distance).
    pub motp: f64,
    /// Detections / objects.
    pub recall: f64,
    /// Detections / (detections + FP).
    pub precision: f64,
    /// Identity true positives.
    pub idtp: f64,
    /// Identity false positives.
    pub idfp: f64,
    /// Identity false negatives.
    pub idfn: f64,
    /// Identity precision.
    pub idp: f64,
    /// Identity recall.
    pub idr: f64,
    /// Identity F1.
    pub idf1: f64,
}

/// The JSON that `gazenav track-eval --json` prints:
/// `{"mota","motp","idf1","fp","fn","id_switches"}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackEvalJson {
    /// Multiple-object tracking accuracy: 1 − (misses + false positives + switches) / objects.
    pub mota: f64,
    /// MOTP (py-motmetrics: mean 1 − IoU of matches).
    pub motp: f64,
    /// Identity F1 (Ristani et al. 2016): F1 of the detections matched under the best one-to-one
    /// assignment of ground-truth to hypothesis tracks.
    pub idf1: f64,
    /// False positives.
    pub fp: u64,
    /// False negatives (misses).
    #[serde(rename = "fn")]
    pub fn_: u64,
    /// Identity switches.
    pub id_switches: u64,
}

impl From<&MotSummary> for TrackEvalJson {
    fn from(s: &MotSummary) -> Self {
        Self {
            mota: s.mota,
            motp: s.motp,
            idf1: s.idf1,
            fp: s.num_false_positives,
            fn_: s.num_misses,
            id_switches: s.num_switches,
        }
    }
}

/// py-motmetrics' `iou_matrix(objs, hyps, max_iou)`: distance 1 − IoU, NaN where it exceeds
/// `max_dist` (0.5 in the MOTChallenge evaluation, i.e. IoU ≥ 0.5 required).
pub fn iou_distance_matrix(objs: &[&MotRow], hyps: &[&MotRow], max_dist: f64) -> CostMatrix {
    CostMatrix::from_fn(objs.len(), hyps.len(), |i, j| {
        let d = 1.0 - iou(&objs[i].bbox(), &hyps[j].bbox());
        // NaN (zero-area boxes) stays NaN: not matchable.
        if d > max_dist {
            f64::NAN
        } else {
            d
        }
    })
}

/// py-motmetrics' `compare_to_groundtruth(gt, dt, 'iou', distth=max_dist)`: every frame that
/// appears in either file is evaluated, in increasing order.
pub fn evaluate_rows(gt: &[MotRow], hyp: &[MotRow], max_dist: f64) -> MotAccumulator {
    evaluate_rows_into(MotAccumulator::new(), gt, hyp, max_dist)
}

/// [`evaluate_rows`] into a given (e.g. differently configured) accumulator.
pub fn evaluate_rows_into(
    mut acc: MotAccumulator,
    gt: &[MotRow],
    hyp: &[MotRow],
    max_dist: f64,
) -> MotAccumulator {
    let gtf = crate::mot::group_by_frame(gt);
    let hyf = crate::mot::group_by_frame(hyp);
    for f in 0..gtf.len().max(hyf.len()) {
        let g: &[&MotRow] = gtf.get(f).map_or(&[], |v| v.as_slice());
        let h: &[&MotRow] = hyf.get(f).map_or(&[], |v| v.as_slice());
        if g.is_empty() && h.is_empty() {
            continue;
        }
        let oids: Vec<i64> = g.iter().map(|r| r.id).collect();
        let hids: Vec<i64> = h.iter().map(|r| r.id).collect();
        let d = iou_distance_matrix(g, h, max_dist);
        acc.update(f as u64 + 1, &oids, &hids, &d);
    }
    acc
}

/// Reads `gt` and `hyp` (see [`crate::mot::read_ground_truth`] and [`crate::mot::read_results`])
/// and evaluates them with IoU distance threshold 0.5.
pub fn evaluate_files(
    gt: impl AsRef<std::path::Path>,
    hyp: impl AsRef<std::path::Path>,
) -> Result<MotSummary, crate::mot::MotError> {
    let g = crate::mot::read_ground_truth(gt)?;
    let h = crate::mot::read_results(hyp)?;
    Ok(evaluate_rows(&g, &h, 0.5).summary())
}

/// A human-readable one-sequence report (what `gazenav track-eval` prints without `--json`).
pub fn render_summary(s: &MotSummary) -> String {
    format!(
        "MOTA {:.4}  MOTP {:.4} (mean 1-IoU)  IDF1 {:.4}  IDP {:.4}  IDR {:.4}\n\
         Rcll {:.4}  Prcn {:.4}  GT {}  MT {}  PT {}  ML {}\n\
         FP {}  FN {}  IDs {}  FM {}  (objects {}, hypotheses {}, frames {})\n",
        s.mota,
        s.motp,
        s.idf1,
        s.idp,
        s.idr,
        s.recall,
        s.precision,
        s.num_unique_objects,
        s.mostly_tracked,
        s.partially_tracked,
        s.mostly_lost,
        s.num_false_positives,
        s.num_misses,
        s.num_switches,
        s.num_fragmentations,
        s.num_objects,
        s.num_predictions,
        s.num_frames
    )
}
