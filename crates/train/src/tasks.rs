//! The training tasks: ViNT, the Motion Planner (optionally aligned with a frozen Gaze
//! Predictor's `A_gaze`, or — as ViNT+CGL — with the recorded gaze map), GNM (optionally with
//! CGL), and the Gaze Predictor (optionally aligned with a frozen planner's `A_act`). All train on **recorded** data: the gaze history is the recorded gaze and the
//! planner's masks come from Semantic Saliency Matching with the recorded gaze (see
//! `docs/train.md` for why).

use crate::batch::{build, same_moment, Batch, Needs, Sources, Window};
use crate::config::PlannerMasks;
use crate::dataset::Data;
use crate::trainer::WindowTask;
use burn::tensor::Device;
use gazenav_models::losses::{
    gaze_loss, planner_loss, pooled_gaze_target, salient_loss, LossParts,
};
use gazenav_models::{
    GazeInput, GazePredictor, Gnm, MotionPlanner, PlannerInput, SalientInput, SalientMaskPredictor,
    Vint,
};
use std::collections::BTreeSet;

fn batch_recorded(
    data: &Data,
    windows: &[Window],
    needs: Needs,
    future: usize,
    device: &Device,
) -> Batch {
    batch_with_masks(data, windows, needs, future, PlannerMasks::Recorded, device)
}

/// The salient set and `M_t` of (recording, step) for the planner's masks `masks` — recorded
/// gaze's, or every visible pedestrian's (the "w/o Gaze" control).
pub fn saliency_of(
    data: &Data,
    masks: PlannerMasks,
    r: usize,
    t: usize,
) -> (&BTreeSet<u32>, &[f32]) {
    let rec = &data.recs[r];
    match masks {
        PlannerMasks::Recorded | PlannerMasks::Shuffled => {
            (&rec.salient[t], rec.masks[t].as_slice())
        }
        PlannerMasks::AllPedestrians => (&rec.visible[t], rec.people[t].as_slice()),
        // No salient set: the stream is the gaze map itself (per-step context masks only).
        PlannerMasks::GazeHeatmap => (&rec.visible[t], rec.gaze_maps[t].as_slice()),
    }
}

/// The moment whose masks a window shows for `masks`: its own, or — the shuffled control — the
/// step half the recording away (real masks of the same scene and statistics, but of another
/// moment).
pub fn moment_of(data: &Data, masks: PlannerMasks, r: usize, t: usize) -> usize {
    match masks {
        PlannerMasks::Shuffled => {
            let n = data.recs[r].steps.len();
            (t + n / 2) % n
        }
        _ => same_moment(r, t),
    }
}

/// A batch with the recorded gaze history and the planner's masks chosen by `masks`.
fn batch_with_masks(
    data: &Data,
    windows: &[Window],
    needs: Needs,
    future: usize,
    masks: PlannerMasks,
    device: &Device,
) -> Batch {
    let g = |r: usize, s: usize| data.recs[r].gaze_norm(s);
    let sal = |r: usize, t: usize| saliency_of(data, masks, r, t);
    let moment = |r: usize, t: usize| moment_of(data, masks, r, t);
    build(
        data,
        windows,
        needs,
        &Sources {
            gaze: &g,
            saliency: &sal,
            moment: &moment,
        },
        future,
        device,
    )
}

/// The Gaze Predictor's input from a batch.
pub fn gaze_input(b: &Batch) -> GazeInput {
    GazeInput {
        frames: b.frames.clone(),
        heatmaps: b.heatmaps.clone().expect("batch with heatmaps"),
        people: b.people.clone().expect("batch with pedestrian masks"),
    }
}

/// The planner's input from a batch (no masks when the batch has none: ViNT).
pub fn planner_input(b: &Batch) -> PlannerInput {
    PlannerInput {
        frames: b.frames.clone(),
        masks: b.masks.clone(),
    }
}

/// ViNT with pooled tokens (`vint_pooled`): MSE on the waypoints.
pub struct VintTask {
    /// Waypoints predicted per sample (the paper's k = 2).
    pub future: usize,
}

impl WindowTask for VintTask {
    type Model = Vint;
    fn needs(&self) -> Needs {
        Needs::default()
    }
    fn loss(&self, m: &Vint, b: &Batch) -> LossParts {
        planner_loss(m.forward(&b.frames), b.waypoints.clone(), None, 0.0)
    }
    fn batch(&self, data: &Data, w: &[Window], device: &Device) -> Batch {
        batch_recorded(data, w, self.needs(), self.future, device)
    }
}

/// Motion Planner: `(1−β)·MSE + β·KL(A_gaze ‖ A_act)`, `A_gaze` from a frozen predictor; and,
/// without masks, gazenav's ViNT (the planner without its mask stream, β = 0).
pub struct PlannerTask {
    /// β: weight of `KL(A_gaze ‖ A_act)` in the planner's loss (0 trains without the partner).
    pub beta: f64,
    /// The frozen Gaze Predictor (required when β > 0).
    pub partner: Option<GazePredictor>,
    /// Waypoints predicted per sample (the paper's k = 2).
    pub future: usize,
    /// Masks the planner trains on (the controls: [`PlannerMasks::Shuffled`],
    /// [`PlannerMasks::AllPedestrians`]); None for the planner without a mask stream (ViNT).
    pub masks: Option<PlannerMasks>,
    /// CGL's weight `w` (ViNT+CGL: `(1−w)·MSE + w·KL(G ‖ A_act)` with `G` the pooled recorded
    /// gaze map); 0 without CGL. Exclusive with β.
    pub cgl: f64,
    /// The attention grid `[h, w]` (the current frame's patch grid), for CGL's target.
    pub grid: [usize; 2],
}

impl WindowTask for PlannerTask {
    type Model = MotionPlanner;
    fn needs(&self) -> Needs {
        Needs {
            masks: self.masks.is_some(),
            heatmaps: self.partner.is_some() && self.beta > 0.0,
            gaze_map: self.cgl > 0.0,
            persons: false,
        }
    }
    fn loss(&self, m: &MotionPlanner, b: &Batch) -> LossParts {
        let out = m.forward(&planner_input(b));
        if self.cgl > 0.0 {
            let g = pooled_gaze_target(b.gaze_map.clone().expect("CGL batch"), self.grid);
            return planner_loss(
                out.waypoints,
                b.waypoints.clone(),
                Some((g, out.attention)),
                self.cgl,
            );
        }
        let attn = match (&self.partner, self.beta > 0.0) {
            (Some(g), true) => Some((g.forward(&gaze_input(b)).attention.detach(), out.attention)),
            _ => None,
        };
        planner_loss(out.waypoints, b.waypoints.clone(), attn, self.beta)
    }
    fn batch(&self, data: &Data, w: &[Window], device: &Device) -> Batch {
        batch_with_masks(
            data,
            w,
            self.needs(),
            self.future,
            self.masks.unwrap_or_default(),
            device,
        )
    }
}

/// GNM: MSE on the waypoints, plus CGL `w·KL(G ‖ A)` on its 1×1-conv attention head when
/// `cgl > 0` (the model must then be built [`Gnm::with_attention`]).
pub struct GnmTask {
    /// Waypoints predicted per sample (the paper's k = 2).
    pub future: usize,
    /// CGL's weight `w`; 0 without CGL.
    pub cgl: f64,
    /// GNM's last feature-map grid `[h, w]`, for CGL's target.
    pub grid: [usize; 2],
}

impl WindowTask for GnmTask {
    type Model = Gnm;
    fn needs(&self) -> Needs {
        Needs {
            gaze_map: self.cgl > 0.0,
            persons: false,
            ..Needs::default()
        }
    }
    fn loss(&self, m: &Gnm, b: &Batch) -> LossParts {
        let out = m.forward(&b.frames);
        let attn = (self.cgl > 0.0).then(|| {
            let g = pooled_gaze_target(b.gaze_map.clone().expect("CGL batch"), self.grid);
            (
                g,
                out.attention.expect("GNM with CGL has an attention head"),
            )
        });
        planner_loss(out.waypoints, b.waypoints.clone(), attn, self.cgl)
    }
    fn batch(&self, data: &Data, w: &[Window], device: &Device) -> Batch {
        batch_recorded(data, w, self.needs(), self.future, device)
    }
}

/// The authors' positive-class weight of SalientMaskPred's BCE (`pos_weight = 3`).
pub const SALIENT_POS_WEIGHT: f64 = 3.0;

/// SalientMaskPred's scorer: BCE with logits ([`salient_loss`]) on whether each pedestrian
/// visible at t is in the recorded-gaze salient set. Train it on windows with at least one
/// visible pedestrian.
pub struct SalientTask {
    /// Positive-class weight ([`SALIENT_POS_WEIGHT`]).
    pub pos_weight: f64,
    /// Waypoints per sample (carried by the batch, unused by the loss).
    pub future: usize,
}

/// The scorer's input from a batch with persons.
pub fn salient_input(b: &Batch) -> SalientInput {
    let p = b.persons.as_ref().expect("batch with persons");
    SalientInput {
        frames: b.frames.clone(),
        person_masks: p.masks.clone(),
        owner: p.owner.clone(),
    }
}

impl WindowTask for SalientTask {
    type Model = SalientMaskPredictor;
    fn needs(&self) -> Needs {
        Needs {
            persons: true,
            ..Needs::default()
        }
    }
    fn loss(&self, m: &SalientMaskPredictor, b: &Batch) -> LossParts {
        let labels = b
            .persons
            .as_ref()
            .expect("batch with persons")
            .labels
            .clone();
        salient_loss(m.forward(&salient_input(b)), labels, self.pos_weight)
    }
    fn batch(&self, data: &Data, w: &[Window], device: &Device) -> Batch {
        batch_recorded(data, w, self.needs(), self.future, device)
    }
}

/// Gaze Predictor: `(1−α)·‖ĝ_t − g_t‖₂ + α·KL(A_act ‖ A_gaze)`, `A_act` from a frozen planner.
pub struct GazeTask {
    /// α: weight of `KL(A_act ‖ A_gaze)` in the predictor's loss (0 trains without the partner).
    pub alpha: f64,
    /// The frozen Motion Planner (required when α > 0).
    pub partner: Option<MotionPlanner>,
    /// Waypoints predicted per sample (the paper's k = 2).
    pub future: usize,
    /// Masks the frozen partner planner sees (those it was trained on).
    pub masks: PlannerMasks,
}

impl WindowTask for GazeTask {
    type Model = GazePredictor;
    fn needs(&self) -> Needs {
        Needs {
            masks: self.partner.is_some() && self.alpha > 0.0,
            heatmaps: true,
            gaze_map: false,
            persons: false,
        }
    }
    fn loss(&self, m: &GazePredictor, b: &Batch) -> LossParts {
        let out = m.forward(&gaze_input(b));
        let attn = match (&self.partner, self.alpha > 0.0) {
            (Some(p), true) => Some((
                p.forward(&planner_input(b)).attention.detach(),
                out.attention,
            )),
            _ => None,
        };
        gaze_loss(
            out.gaze,
            b.gaze.clone(),
            b.gaze_valid.clone(),
            attn,
            self.alpha,
        )
    }
    fn batch(&self, data: &Data, w: &[Window], device: &Device) -> Batch {
        batch_with_masks(data, w, self.needs(), self.future, self.masks, device)
    }
}
