//! Lee's (2022) grid flow: the image is divided into M×N cells, the best Shi–Tomasi corner of
//! each cell is tracked into the next frame with pyramidal LK, cells whose flow disagrees with
//! their neighbours and cells covered by pedestrian boxes are emptied, and empty cells are filled
//! by linear interpolation.

use super::corners::{best_in_rect, min_eigen_response};
use super::image::FImage;
use super::lk::{LkConfig, LkPair};
use crate::bbox::BBox;

/// Grid-flow settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridConfig {
    /// Cells across (M). Lee (2022) gives no number; 8 × 6 makes square 20-pixel cells on the
    /// simulator's 160×120 frames (and 200-pixel cells on Neon's 1600×1200).
    pub cols: usize,
    /// Cells down (N).
    pub rows: usize,
    /// Shi–Tomasi block size (OpenCV `cornerMinEigenVal` default 3).
    pub block: usize,
    /// A cell's corner must reach this fraction of the strongest response in the image
    /// (OpenCV `goodFeaturesToTrack`'s `qualityLevel`, 0.01 in OpenCV's documentation).
    pub quality: f32,
    /// Lucas–Kanade settings (OpenCV defaults).
    pub lk: LkConfig,
    /// Neighbour test: Westerweel & Scarano (2005)'s normalised median test, the standard
    /// outlier test for flow vectors on a grid: a vector is dropped when
    /// `|d − median(neighbours)| / (median(|neighbour − median|) + ε) > threshold`, per component.
    /// Their published defaults: `ε = 0.1` pixel, threshold 2.
    pub median_eps_px: f64,
    /// Threshold of the normalised median test (2).
    pub median_threshold: f64,
    /// Boxes are grown by this many pixels on every side before cells touching them are
    /// emptied (0: the box itself, as Lee 2022).
    pub box_margin_px: f64,
}

impl Default for GridConfig {
    fn default() -> Self {
        GridConfig {
            cols: 8,
            rows: 6,
            block: 3,
            quality: 0.01,
            lk: LkConfig::default(),
            median_eps_px: 0.1,
            median_threshold: 2.0,
            box_margin_px: 0.0,
        }
    }
}

/// Why a cell has no measured flow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellState {
    /// Tracked and kept.
    Measured,
    /// No corner above the quality level.
    NoCorner,
    /// LK lost the point.
    Lost,
    /// Covered by a pedestrian box.
    Masked,
    /// Rejected by the neighbour median test.
    Outlier,
}

/// One cell of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// The tracked corner (measured cells) or the cell centre (filled ones), pixels.
    pub p: (f64, f64),
    /// Flow into the next frame, pixels (interpolated where not measured; `None` when the whole
    /// grid is empty).
    pub d: Option<(f64, f64)>,
    /// What happened to the cell.
    pub state: CellState,
}

/// The grid flow between two frames.
#[derive(Debug, Clone, PartialEq)]
pub struct GridFlow {
    /// Cells across.
    pub cols: usize,
    /// Cells down.
    pub rows: usize,
    /// Cells, row-major.
    pub cells: Vec<Cell>,
}

/// Median (sorts `v` in place); NaN for an empty slice.
pub(crate) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

impl GridFlow {
    /// Computes the grid flow from `prev` to `next`, ignoring cells that touch any of `boxes`
    /// (pedestrians in the previous frame).
    pub fn compute(prev: &FImage, next: &FImage, boxes: &[BBox], cfg: &GridConfig) -> GridFlow {
        let resp = min_eigen_response(prev, cfg.block);
        let max_r = resp.data.iter().cloned().fold(0.0f32, f32::max);
        let min_r = cfg.quality * max_r;
        let pair = LkPair::new(prev, next, cfg.lk);
        let (cw, ch) = (
            prev.w as f64 / cfg.cols as f64,
            prev.h as f64 / cfg.rows as f64,
        );
        let m = cfg.box_margin_px;
        let mut cells = Vec::with_capacity(cfg.cols * cfg.rows);
        for r in 0..cfg.rows {
            for c in 0..cfg.cols {
                let (x0, y0) = (c as f64 * cw, r as f64 * ch);
                let (x1, y1) = (x0 + cw, y0 + ch);
                let centre = ((x0 + x1) / 2.0 - 0.5, (y0 + y1) / 2.0 - 0.5);
                // Box corners are pixel edges; a cell covers pixel edges [x0, x1).
                let masked = boxes
                    .iter()
                    .any(|b| b.x1 - m < x1 && b.x2 + m > x0 && b.y1 - m < y1 && b.y2 + m > y0);
                if masked {
                    cells.push(Cell {
                        p: centre,
                        d: None,
                        state: CellState::Masked,
                    });
                    continue;
                }
                let best = best_in_rect(
                    &resp,
                    x0.ceil() as usize,
                    y0.ceil() as usize,
                    x1.ceil() as usize,
                    y1.ceil() as usize,
                    min_r,
                );
                let Some((px, py, _)) = best else {
                    cells.push(Cell {
                        p: centre,
                        d: None,
                        state: CellState::NoCorner,
                    });
                    continue;
                };
                let p = (px as f64, py as f64);
                let t = pair.track(p);
                if t.ok {
                    cells.push(Cell {
                        p,
                        d: Some((t.next.0 - p.0, t.next.1 - p.1)),
                        state: CellState::Measured,
                    });
                } else {
                    cells.push(Cell {
                        p,
                        d: None,
                        state: CellState::Lost,
                    });
                }
            }
        }
        let mut g = GridFlow {
            cols: cfg.cols,
            rows: cfg.rows,
            cells,
        };
        g.median_test(cfg.median_eps_px, cfg.median_threshold);
        g.fill();
        g
    }

    /// Westerweel–Scarano normalised median test over the 8-neighbourhood of measured cells
    /// (decided on the measurements before any cell is removed, so the order does not matter).
    fn median_test(&mut self, eps: f64, thr: f64) {
        let mut drop = vec![false; self.cells.len()];
        for r in 0..self.rows {
            for c in 0..self.cols {
                let i = r * self.cols + c;
                let Some(d) = self.measured(i) else { continue };
                let mut nb: Vec<(f64, f64)> = Vec::with_capacity(8);
                for dr in -1i64..=1 {
                    for dc in -1i64..=1 {
                        let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                        if (dr, dc) == (0, 0)
                            || rr < 0
                            || cc < 0
                            || rr >= self.rows as i64
                            || cc >= self.cols as i64
                        {
                            continue;
                        }
                        if let Some(v) = self.measured(rr as usize * self.cols + cc as usize) {
                            nb.push(v);
                        }
                    }
                }
                // With fewer than two neighbours there is nothing to compare with.
                if nb.len() < 2 {
                    continue;
                }
                for k in 0..2 {
                    let comp = |v: &(f64, f64)| if k == 0 { v.0 } else { v.1 };
                    let mut vals: Vec<f64> = nb.iter().map(comp).collect();
                    let med = median(&mut vals);
                    let mut res: Vec<f64> = nb.iter().map(|v| (comp(v) - med).abs()).collect();
                    let rm = median(&mut res);
                    if (comp(&d) - med).abs() / (rm + eps) > thr {
                        drop[i] = true;
                    }
                }
            }
        }
        for (cell, dr) in self.cells.iter_mut().zip(drop) {
            if dr {
                cell.d = None;
                cell.state = CellState::Outlier;
            }
        }
    }

    fn measured(&self, i: usize) -> Option<(f64, f64)> {
        let c = &self.cells[i];
        if c.state == CellState::Measured {
            c.d
        } else {
            None
        }
    }

    /// Fills empty cells: linear interpolation along each row between the nearest measured
    /// cells on either side (the nearest one's value beyond the last), then the same down each
    /// column for rows that had no measured cell at all.
    fn fill(&mut self) {
        let (rows, cols) = (self.rows, self.cols);
        let mut grid: Vec<Option<(f64, f64)>> =
            (0..rows * cols).map(|i| self.measured(i)).collect();
        let interp = |line: &mut [Option<(f64, f64)>]| {
            let known: Vec<usize> = (0..line.len()).filter(|&i| line[i].is_some()).collect();
            if known.is_empty() {
                return false;
            }
            for i in 0..line.len() {
                if line[i].is_some() {
                    continue;
                }
                let left = known.iter().rev().find(|&&k| k < i).copied();
                let right = known.iter().find(|&&k| k > i).copied();
                line[i] = match (left, right) {
                    (Some(a), Some(b)) => {
                        let (va, vb) = (line[a].unwrap(), line[b].unwrap());
                        let t = (i - a) as f64 / (b - a) as f64;
                        Some((va.0 + t * (vb.0 - va.0), va.1 + t * (vb.1 - va.1)))
                    }
                    (Some(a), None) => line[a],
                    (None, Some(b)) => line[b],
                    (None, None) => None,
                };
            }
            true
        };
        let mut row_done = vec![false; rows];
        for (r, done) in row_done.iter_mut().enumerate() {
            *done = interp(&mut grid[r * cols..(r + 1) * cols]);
        }
        for c in 0..cols {
            let mut col: Vec<Option<(f64, f64)>> = (0..rows)
                .map(|r| {
                    if row_done[r] {
                        grid[r * cols + c]
                    } else {
                        None
                    }
                })
                .collect();
            interp(&mut col);
            for r in 0..rows {
                if !row_done[r] {
                    grid[r * cols + c] = col[r];
                }
            }
        }
        for (cell, v) in self.cells.iter_mut().zip(grid) {
            if cell.state != CellState::Measured {
                cell.d = v;
            }
        }
    }

    /// Measured cells only: `(point, flow)`.
    pub fn measured_vectors(&self) -> Vec<((f64, f64), (f64, f64))> {
        self.cells
            .iter()
            .filter(|c| c.state == CellState::Measured)
            .filter_map(|c| c.d.map(|d| (c.p, d)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(x: f64, y: f64) -> f64 {
        128.0
            + 40.0 * (0.21 * x + 0.13 * y).sin()
            + 30.0 * (0.17 * x - 0.29 * y + 1.0).sin()
            + 25.0 * (0.37 * x + 0.05 * y + 2.0).cos()
    }

    #[test]
    fn uniform_shift_with_a_moving_patch_and_a_box() {
        // Background shifts by (1.5, 0.5); a 20×20 patch at cell (2, 2) moves the other way
        // (an unmasked pedestrian): the median test must drop it, and a masked box's cells are
        // emptied and refilled by interpolation.
        let moving = |x: f64, y: f64| (45.0..56.0).contains(&x) && (45.0..56.0).contains(&y);
        let prev = FImage::from_fn(160, 120, |x, y| {
            if moving(x, y) {
                255.0 - texture(x, y)
            } else {
                texture(x, y)
            }
        });
        let next = FImage::from_fn(160, 120, |x, y| {
            if moving(x + 3.0, y) {
                255.0 - texture(x + 3.0, y)
            } else {
                texture(x - 1.5, y - 0.5)
            }
        });
        let boxes = [BBox::new(105.0, 65.0, 118.0, 98.0)];
        let mut cfg = GridConfig::default();
        cfg.lk.win = 9;
        let g = GridFlow::compute(&prev, &next, &boxes, &cfg);
        let masked: Vec<usize> = (0..48)
            .filter(|&i| g.cells[i].state == CellState::Masked)
            .collect();
        assert_eq!(masked, vec![3 * 8 + 5, 4 * 8 + 5]);
        for (i, c) in g.cells.iter().enumerate() {
            let d = c.d.expect("every cell filled");
            assert!(
                (d.0 - 1.5).abs() < 0.2 && (d.1 - 0.5).abs() < 0.2,
                "cell {i} {:?}: {d:?}",
                c.state
            );
        }
        assert_eq!(g.cells[2 * 8 + 2].state, CellState::Outlier);
    }
}
