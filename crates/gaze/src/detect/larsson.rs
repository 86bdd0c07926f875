//! Fixation or smooth pursuit by the four spatial criteria of Larsson, Nyström, Andersson &
//! Stridh (2015), "Detection of fixations and smooth pursuit movements in high-speed
//! eye-tracking data", Biomedical Signal Processing and Control 18:145–152,
//! doi 10.1016/j.bspc.2014.12.008, applied to the fixation / pursuit segments that REMoDNaV's
//! velocity criterion ([`super::pursuit`]) leaves in an inter-saccadic piece.
//!
//! Per segment (positions in degrees):
//! * dispersion p_D = d_PC2 / d_PC1, the ranges of the positions along their second and first
//!   principal axes (near 1 for a round cloud, near 0 for a line);
//! * consistency of direction p_CD = d_E / d_PC1, d_E the distance from the first to the last
//!   position;
//! * positional displacement p_PD = d_E / L, L the length of the trajectory (the sum of the
//!   sample-to-sample distances);
//! * spatial range p_R = √(range_x² + range_y²).
//!
//! Criteria C1 = p_D < η_D, C2 = p_CD > η_CD, C3 = p_PD > η_PD, C4 = p_R > η_maxFix. All four
//! true: pursuit; none: fixation; otherwise uncertain. An uncertain segment with C3 false is
//! fixation-like: pursuit if C4, else fixation. One with C3 true is pursuit-like: it is merged
//! with the neighbouring segments of its piece that are not fixations and whose mean direction is
//! within φ of its own; the merged stretch is pursuit if its spatial range exceeds η_minSmp, else
//! fixation. [`Default`] gives the paper's thresholds (its Table 1).
//!
//! The paper's own preliminary segmentation (Rayleigh tests of the sample directions in 22 ms
//! windows) is not used: the segments are REMoDNaV's (runs of the 4 Hz low-passed speed above or
//! below 2 °/s, ≥ 40 ms), so that its boundaries between fixation and pursuit are kept and only
//! each segment's label is decided by the spatial criteria.

use super::remodnav::{Class, Ev};

/// Thresholds of Larsson et al. (2015); [`Default`] gives the published values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LarssonParams {
    /// η_D: a segment is pursuit-like when its dispersion p_D is below this.
    pub eta_d: f64,
    /// η_CD: … when its consistency of direction p_CD is above this.
    pub eta_cd: f64,
    /// η_PD: … when its positional displacement p_PD is above this.
    pub eta_pd: f64,
    /// η_maxFix: … when its spatial range p_R is above this many degrees.
    pub max_fix_deg: f64,
    /// η_minSmp: a merged pursuit-like stretch is pursuit when its spatial range exceeds this
    /// many degrees.
    pub min_pursuit_deg: f64,
    /// φ: neighbouring segments move in the same direction when their mean directions differ by
    /// at most this many degrees.
    pub phi_deg: f64,
    /// What the criteria judge: each of REMoDNaV's segments (the paper's procedure, default) or
    /// the whole inter-saccadic piece ([`LarssonScope::Piece`]).
    pub scope: LarssonScope,
}

/// What Larsson et al.'s criteria are computed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LarssonScope {
    /// Each fixation / pursuit segment of a piece, both stages of the paper (merging of
    /// pursuit-like neighbours included).
    #[default]
    Segments,
    /// The whole inter-saccadic piece as one segment: when it is a fixation by the paper's first
    /// stage (no criterion holds) or by its second stage for fixation-like segments (p_PD ≤ η_PD
    /// and p_R ≤ η_maxFix), every pursuit segment REMoDNaV found in it becomes fixation;
    /// otherwise REMoDNaV's labels stand. A variant designed on the Andersson et al. development
    /// set (docs/gaze.md), not the paper's procedure.
    Piece,
}

impl Default for LarssonParams {
    fn default() -> Self {
        LarssonParams {
            eta_d: 0.45,
            eta_cd: 0.5,
            eta_pd: 0.2,
            max_fix_deg: 1.9,
            min_pursuit_deg: 1.7,
            phi_deg: 45.0,
            scope: LarssonScope::Segments,
        }
    }
}

/// The four parameters of one segment and its mean direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Criteria {
    /// Dispersion p_D.
    pub(super) p_d: f64,
    /// Consistency of direction p_CD.
    pub(super) p_cd: f64,
    /// Positional displacement p_PD.
    pub(super) p_pd: f64,
    /// Spatial range p_R, degrees.
    pub(super) p_r: f64,
    /// Mean of the unit sample-to-sample direction vectors (not normalised).
    pub(super) dir: (f64, f64),
}

/// Spatial range √(range_x² + range_y²) of positions, degrees (NaN skipped).
fn spatial_range(x: &[f64], y: &[f64]) -> f64 {
    let mm = |v: &[f64]| {
        v.iter()
            .filter(|a| a.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
                (lo.min(a), hi.max(a))
            })
    };
    let ((x0, x1), (y0, y1)) = (mm(x), mm(y));
    if x0 > x1 || y0 > y1 {
        return 0.0;
    }
    (x1 - x0).hypot(y1 - y0)
}

/// The criteria of the positions `x`, `y` (degrees, no NaN expected: a piece is free of missing
/// data; NaN samples are skipped all the same).
pub(super) fn criteria(x: &[f64], y: &[f64]) -> Criteria {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    let n = pts.len();
    if n < 2 {
        return Criteria {
            p_d: 1.0,
            p_cd: 0.0,
            p_pd: 0.0,
            p_r: 0.0,
            dir: (0.0, 0.0),
        };
    }
    let (mx, my) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (mx / n as f64, my / n as f64);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for &(a, b) in &pts {
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
        sxy += (a - mx) * (b - my);
    }
    // First principal axis of the 2 × 2 covariance: angle ½·atan2(2 sxy, sxx − syy).
    let th = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (c, s) = (th.cos(), th.sin());
    let range = |f: &dyn Fn(&(f64, f64)) -> f64| {
        pts.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let v = f(p);
                (lo.min(v), hi.max(v))
            })
    };
    let r1 = range(&|p| (p.0 - mx) * c + (p.1 - my) * s);
    let r2 = range(&|p| -(p.0 - mx) * s + (p.1 - my) * c);
    let (d1, d2) = (r1.1 - r1.0, r2.1 - r2.0);
    let (first, last) = (pts[0], pts[n - 1]);
    let de = (last.0 - first.0).hypot(last.1 - first.1);
    let mut len = 0.0;
    let (mut ux, mut uy) = (0.0, 0.0);
    for w in pts.windows(2) {
        let (dx, dy) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        let d = dx.hypot(dy);
        len += d;
        if d > 0.0 {
            ux += dx / d;
            uy += dy / d;
        }
    }
    let ratio = |a: f64, b: f64, none: f64| if b > 0.0 { a / b } else { none };
    Criteria {
        p_d: ratio(d2, d1, 1.0),
        p_cd: ratio(de, d1, 0.0),
        p_pd: ratio(de, len, 0.0),
        p_r: spatial_range(x, y),
        dir: (ux / (n - 1) as f64, uy / (n - 1) as f64),
    }
}

/// Angle between two direction vectors, degrees (180 if either is zero).
fn angle_deg(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (na, nb) = (a.0.hypot(a.1), b.0.hypot(b.1));
    if na == 0.0 || nb == 0.0 {
        return 180.0;
    }
    ((a.0 * b.0 + a.1 * b.1) / (na * nb))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// First-stage verdict of a segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage1 {
    Fixation,
    Pursuit,
    /// Uncertain, C3 false.
    FixationLike,
    /// Uncertain, C3 true.
    PursuitLike,
}

/// Relabels the fixation / pursuit segments `evs` of one inter-saccadic piece (contiguous, in
/// time order, indices into `x`, `y`) by Larsson et al.'s criteria. Other events are left alone.
pub(super) fn relabel(x: &[f64], y: &[f64], evs: &mut [Ev], p: &LarssonParams) {
    if p.scope == LarssonScope::Piece {
        let c = criteria(x, y);
        if stage1(&c, p) == Stage1::Fixation
            || (stage1(&c, p) == Stage1::FixationLike && c.p_r <= p.max_fix_deg)
        {
            for e in evs.iter_mut().filter(|e| e.class == Class::Pursuit) {
                e.class = Class::Fixation;
            }
        }
        return;
    }
    let crit: Vec<Criteria> = evs
        .iter()
        .map(|e| criteria(&x[e.start..e.end], &y[e.start..e.end]))
        .collect();
    let stage: Vec<Option<Stage1>> = evs
        .iter()
        .zip(&crit)
        .map(|(e, c)| matches!(e.class, Class::Fixation | Class::Pursuit).then(|| stage1(c, p)))
        .collect();
    for i in 0..evs.len() {
        let class = match stage[i] {
            None => continue,
            Some(Stage1::Pursuit) => Class::Pursuit,
            Some(Stage1::Fixation) => Class::Fixation,
            Some(Stage1::FixationLike) => {
                if crit[i].p_r > p.max_fix_deg {
                    Class::Pursuit
                } else {
                    Class::Fixation
                }
            }
            Some(Stage1::PursuitLike) => {
                // Neighbours moving the same way and not fixations join the stretch.
                let joins = |j: usize| {
                    matches!(stage[j], Some(s) if s != Stage1::Fixation)
                        && angle_deg(crit[j].dir, crit[i].dir) <= p.phi_deg
                };
                let (mut a, mut b) = (i, i);
                while a > 0 && joins(a - 1) {
                    a -= 1;
                }
                while b + 1 < evs.len() && joins(b + 1) {
                    b += 1;
                }
                let (s, e) = (evs[a].start, evs[b].end);
                if spatial_range(&x[s..e], &y[s..e]) > p.min_pursuit_deg {
                    Class::Pursuit
                } else {
                    Class::Fixation
                }
            }
        };
        evs[i].class = class;
    }
}

/// First-stage verdict of one segment's criteria.
fn stage1(c: &Criteria, p: &LarssonParams) -> Stage1 {
    let c3 = c.p_pd > p.eta_pd;
    let n = [
        c.p_d < p.eta_d,
        c.p_cd > p.eta_cd,
        c3,
        c.p_r > p.max_fix_deg,
    ]
    .iter()
    .filter(|b| **b)
    .count();
    match (n, c3) {
        (4, _) => Stage1::Pursuit,
        (0, _) => Stage1::Fixation,
        (_, false) => Stage1::FixationLike,
        (_, true) => Stage1::PursuitLike,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic uniform noise in [−a/2, a/2).
    fn noise(seed: &mut u64, a: f64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        a * (((*seed >> 33) as f64 / (1u64 << 31) as f64) - 0.5)
    }

    fn one(x: &[f64], y: &[f64]) -> Class {
        let mut ev = [Ev {
            class: Class::Pursuit,
            start: 0,
            end: x.len(),
        }];
        relabel(x, y, &mut ev, &LarssonParams::default());
        ev[0].class
    }

    #[test]
    fn criteria_of_a_line_and_of_a_cloud() {
        // A straight line: no second axis, start-to-end = the whole range and the trajectory.
        let x: Vec<f64> = (0..100).map(|i| 0.03 * i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 0.5 * v).collect();
        let c = criteria(&x, &y);
        assert!(c.p_d < 1e-9, "{c:?}");
        assert!(
            (c.p_cd - 1.0).abs() < 1e-9 && (c.p_pd - 1.0).abs() < 1e-9,
            "{c:?}"
        );
        assert!((c.p_r - 2.97 * 1.25f64.sqrt()).abs() < 1e-9, "{c:?}");
        // Jitter around a point: round, the trajectory far longer than the displacement.
        let mut seed = 3;
        let x: Vec<f64> = (0..150).map(|_| noise(&mut seed, 0.2)).collect();
        let y: Vec<f64> = (0..150).map(|_| noise(&mut seed, 0.2)).collect();
        let c = criteria(&x, &y);
        assert!(c.p_d > 0.45 && c.p_pd < 0.2 && c.p_r < 0.3, "{c:?}");
    }

    #[test]
    fn slow_drift_is_pursuit_and_jitter_is_fixation() {
        let sr = 500.0;
        let mut seed = 11;
        // 300 ms at 8 °/s (2.4°) with 0.02° jitter: all four criteria hold.
        let x: Vec<f64> = (0..150)
            .map(|i| 8.0 * i as f64 / sr + noise(&mut seed, 0.02))
            .collect();
        let y: Vec<f64> = (0..150).map(|_| noise(&mut seed, 0.02)).collect();
        assert_eq!(one(&x, &y), Class::Pursuit);
        // 400 ms at 5 °/s: a slow but steady pursuit spanning 2.0° (> η_maxFix 1.9°).
        let x: Vec<f64> = (0..200)
            .map(|i| 5.0 * i as f64 / sr + noise(&mut seed, 0.02))
            .collect();
        let y: Vec<f64> = (0..200).map(|_| noise(&mut seed, 0.02)).collect();
        assert_eq!(one(&x, &y), Class::Pursuit);
        // A fixation jittering by 0.1° with a slow drift of 0.5° over 400 ms (1.25 °/s, the
        // speed REMoDNaV's low-passed 2 °/s criterion can exceed with noise): fixation.
        let x: Vec<f64> = (0..200)
            .map(|i| 1.25 * i as f64 / sr + noise(&mut seed, 0.1))
            .collect();
        let y: Vec<f64> = (0..200).map(|_| noise(&mut seed, 0.1)).collect();
        assert_eq!(one(&x, &y), Class::Fixation);
        // A steady 1° drift in 200 ms (5 °/s) is pursuit-like (C1–C3) but spans less than
        // η_maxFix and η_minSmp: fixation, as the paper's second stage decides.
        let x: Vec<f64> = (0..100)
            .map(|i| 5.0 * i as f64 / sr + noise(&mut seed, 0.02))
            .collect();
        let y: Vec<f64> = (0..100).map(|_| noise(&mut seed, 0.02)).collect();
        let c = criteria(&x, &y);
        assert!(
            c.p_d < 0.45 && c.p_cd > 0.5 && c.p_pd > 0.2 && c.p_r < 1.7,
            "{c:?}"
        );
        assert_eq!(one(&x, &y), Class::Fixation);
    }

    #[test]
    fn pursuit_like_neighbours_moving_the_same_way_merge() {
        let sr = 500.0;
        let mut seed = 5;
        // Two 200 ms segments at 5 °/s in the same direction (1° each, 2° together).
        let x: Vec<f64> = (0..200)
            .map(|i| 5.0 * i as f64 / sr + noise(&mut seed, 0.02))
            .collect();
        let y: Vec<f64> = (0..200).map(|_| noise(&mut seed, 0.02)).collect();
        let mk = |s, e| Ev {
            class: Class::Fixation,
            start: s,
            end: e,
        };
        let mut ev = [mk(0, 100), mk(100, 200)];
        relabel(&x, &y, &mut ev, &LarssonParams::default());
        assert_eq!([ev[0].class, ev[1].class], [Class::Pursuit; 2]);
        // The second going back the way the first came: each stays alone, 1° → fixation.
        let x2: Vec<f64> = (0..200)
            .map(|i| if i < 100 { x[i] } else { x[199 - i] })
            .collect();
        let mut ev = [mk(0, 100), mk(100, 200)];
        relabel(&x2, &y, &mut ev, &LarssonParams::default());
        assert_eq!([ev[0].class, ev[1].class], [Class::Fixation; 2]);
    }

    #[test]
    fn piece_scope_turns_pursuit_inside_a_jittering_fixation_into_fixation() {
        let piece = LarssonParams {
            scope: LarssonScope::Piece,
            ..LarssonParams::default()
        };
        let mk = |class, s, e| Ev {
            class,
            start: s,
            end: e,
        };
        let mut seed = 21;
        // 400 ms of 0.1° jitter with a 0.3° drift in its middle, which REMoDNaV called pursuit.
        let x: Vec<f64> = (0..200)
            .map(|i| 0.3 * ((i as f64 - 80.0) / 40.0).clamp(0.0, 1.0) + noise(&mut seed, 0.1))
            .collect();
        let y: Vec<f64> = (0..200).map(|_| noise(&mut seed, 0.1)).collect();
        let mut ev = [
            mk(Class::Fixation, 0, 80),
            mk(Class::Pursuit, 80, 120),
            mk(Class::Fixation, 120, 200),
        ];
        relabel(&x, &y, &mut ev, &piece);
        assert!(ev.iter().all(|e| e.class == Class::Fixation), "{ev:?}");
        // A 3° ramp after a fixation is no fixation as a whole: REMoDNaV's labels stand.
        let x: Vec<f64> = (0..200)
            .map(|i| 3.0 * ((i as f64 - 100.0) / 100.0).max(0.0) + noise(&mut seed, 0.02))
            .collect();
        let mut ev = [mk(Class::Fixation, 0, 100), mk(Class::Pursuit, 100, 200)];
        relabel(&x, &y, &mut ev, &piece);
        assert_eq!(
            [ev[0].class, ev[1].class],
            [Class::Fixation, Class::Pursuit]
        );
    }

    #[test]
    fn through_remodnav_a_drifting_fixation_stays_fixation_and_a_ramp_pursuit() {
        use super::super::pursuit::{fix_or_pursuit, PursuitParams};
        let sr = 500.0;
        let mut seed = 8;
        // 600 ms: jitter of 0.15° plus a drift of 2.5 °/s for 200 ms (0.5°) in the middle,
        // which REMoDNaV's 2 °/s criterion on the 4 Hz low-passed speed calls pursuit.
        let raw: (Vec<f64>, Vec<f64>) = (0..300)
            .map(|i| {
                let t = i as f64 / sr;
                let x = 2.5 * (t - 0.2).clamp(0.0, 0.2) + noise(&mut seed, 0.15);
                (x, noise(&mut seed, 0.15))
            })
            .unzip();
        let plain = fix_or_pursuit(
            &raw.0,
            &raw.1,
            (&raw.0, &raw.1),
            sr,
            &PursuitParams::default(),
        );
        assert!(plain.iter().any(|e| e.class == Class::Pursuit), "{plain:?}");
        for scope in [LarssonScope::Segments, LarssonScope::Piece] {
            let p = PursuitParams {
                larsson: Some(LarssonParams {
                    scope,
                    ..LarssonParams::default()
                }),
                ..PursuitParams::default()
            };
            let ev = fix_or_pursuit(&raw.0, &raw.1, (&raw.0, &raw.1), sr, &p);
            assert!(
                ev.iter().all(|e| e.class == Class::Fixation),
                "{scope:?}: {ev:?}"
            );
            // 300 ms still, 400 ms at 10 °/s (4°), 300 ms still: the pursuit is kept.
            let x: Vec<f64> = (0..500)
                .map(|i| 10.0 * (i as f64 / sr - 0.3).clamp(0.0, 0.4) + noise(&mut seed, 0.02))
                .collect();
            let y: Vec<f64> = (0..500).map(|_| noise(&mut seed, 0.02)).collect();
            let ev = fix_or_pursuit(&x, &y, (&x, &y), sr, &p);
            let classes: Vec<Class> = ev.iter().map(|e| e.class).collect();
            assert_eq!(
                classes,
                [Class::Fixation, Class::Pursuit, Class::Fixation],
                "{scope:?}: {ev:?}"
            );
        }
    }
}
