//! `gazenav analyze`: Table 1, every event kind's statistics, coupling points and violin plots of
//! a dataset, written to a folder.

use crate::coupling::{self, CouplingOptions, MEASURES};
use crate::detect::Params;
use crate::eventstats;
use crate::output::write_atomic;
use crate::table1::{self, Row, Table1Options};
use crate::view::RecordingView;
use gazenav_data::{open_dataset, DataError, Result};
use gazenav_viz::{violin_figure, Violin, ViolinPanel};
use std::path::{Path, PathBuf};

/// Options of an analysis.
#[derive(Debug, Clone, Default)]
pub struct AnalyzeOptions {
    /// Table 1 options.
    pub table1: Table1Options,
    /// Coupling options.
    pub coupling: CouplingOptions,
    /// Detector for recordings without stored events (or all, with `redetect`).
    pub params: Params,
    /// Detect events even where the recordings store some.
    pub redetect: bool,
    /// Detect eye-in-head movement even where a recording has an IMU (by default its gyroscope
    /// makes the detection gaze-in-world).
    pub no_imu: bool,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Report {
    /// Table 1 rows (scenarios, then total).
    pub rows: Vec<Row>,
    /// Every event kind per scenario (`event_stats.*`).
    pub event_rows: Vec<crate::eventstats::EventRow>,
    /// Coupling points.
    pub coupling_points: usize,
    /// Fixations on pedestrians that could not be used for coupling.
    pub coupling_skipped: usize,
    /// Recordings whose events were detected here.
    pub detected: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Fig. 4's colours: angle change red, acceleration green.
const COLORS: [(u8, u8, u8); 2] = [(214, 39, 40), (44, 160, 44)];

fn write_text(path: &Path, text: &str, files: &mut Vec<PathBuf>) -> Result<()> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    files.push(path.to_path_buf());
    Ok(())
}

/// Analyses dataset `dir` into folder `out`.
pub fn analyze(dir: &Path, out: &Path, o: &AnalyzeOptions) -> Result<Report> {
    std::fs::create_dir_all(out).map_err(|e| DataError::io(out, e))?;
    let mut views = vec![];
    for rec in open_dataset(dir)? {
        views.push(RecordingView::load_with(
            rec, &o.params, o.redetect, !o.no_imu,
        )?);
    }
    let detected = views.iter().filter(|v| v.events_detected).count();
    let rows = table1::table1(&views, &o.table1);
    let mut files = vec![];
    write_text(&out.join("table1.md"), &table1::markdown(&rows), &mut files)?;
    write_text(&out.join("table1.csv"), &table1::csv(&rows), &mut files)?;
    let json = serde_json::to_string_pretty(&table1::json(&rows)).expect("serialisable") + "\n";
    write_text(&out.join("table1.json"), &json, &mut files)?;
    let event_rows = eventstats::event_stats(&views);
    write_text(
        &out.join("event_stats.md"),
        &eventstats::markdown(&event_rows),
        &mut files,
    )?;
    write_text(
        &out.join("event_stats.csv"),
        &eventstats::csv(&event_rows),
        &mut files,
    )?;
    let json =
        serde_json::to_string_pretty(&eventstats::json(&event_rows)).expect("serialisable") + "\n";
    write_text(&out.join("event_stats.json"), &json, &mut files)?;
    let c = coupling::coupling(&views, &o.coupling);
    write_text(
        &out.join("coupling.csv"),
        &coupling::csv(&c.points),
        &mut files,
    )?;
    let mut pvals =
        String::from("scenario,measure,attribute,group_a,n_a,group_b,n_b,p_mann_whitney\n");
    for row in rows.iter().filter(|r| r.name != "total") {
        let pts: Vec<_> = c.points.iter().filter(|p| p.scenario == row.name).collect();
        let panels = coupling::panels(&pts);
        let vp: Vec<ViolinPanel> = panels
            .iter()
            .map(|p| {
                let mi = MEASURES.iter().position(|m| m.0 == p.measure).unwrap_or(0);
                let ptxt = match p.p {
                    None => "p = n/a".to_string(),
                    Some(p) if p < 0.001 => format!("p = {p:.1e}"),
                    Some(p) => format!("p = {p:.3}"),
                };
                pvals += &format!(
                    "{},{},{},{},{},{},{},{}\n",
                    row.name,
                    p.measure,
                    p.attribute,
                    p.labels[0],
                    p.groups[0].len(),
                    p.labels[1],
                    p.groups[1].len(),
                    p.p.map_or(String::new(), |p| format!("{p:.6}"))
                );
                ViolinPanel {
                    title: format!("{}: {ptxt}", p.attribute),
                    y_label: MEASURES[mi].1.into(),
                    violins: (0..2)
                        .map(|k| Violin {
                            label: p.labels[k].into(),
                            values: p.groups[k].clone(),
                        })
                        .collect(),
                    color: COLORS[mi],
                }
            })
            .collect();
        let (png, svg) = (
            out.join(format!("violin_{}.png", row.name)),
            out.join(format!("violin_{}.svg", row.name)),
        );
        let title = format!("{} — {} fixations on pedestrians", row.name, pts.len());
        violin_figure(&title, &vp, 3, &png, &svg).map_err(|m| DataError::file(&png, m))?;
        files.push(png);
        files.push(svg);
    }
    write_text(&out.join("coupling_tests.csv"), &pvals, &mut files)?;
    Ok(Report {
        rows,
        event_rows,
        coupling_points: c.points.len(),
        coupling_skipped: c.skipped,
        detected,
        files,
    })
}
