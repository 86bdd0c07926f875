//! The expert controller's commands (`actions.csv`): the action labels of imitation learning.
//!
//! A simulated recording holds one row per control step (50 Hz): the walker's heading as the
//! controller saw it, the commanded heading and speed, and the controller's mode (0 normal, 1
//! while a manoeuvre is under way: passing, a committed veer, a swerve). Imported recordings have
//! no such file: [`Recording::actions`] is then empty. The label of a frame is the last row at or
//! before the frame's time ([`action_at`]).

use crate::error::{DataError, MonotonicCheck, Result};
use crate::format::{csv_lines, field, files, finite, split, Recording};

/// Header of `actions.csv`.
pub const ACTIONS_HEADER: &str = "t_ns,heading_rad,cmd_heading_rad,cmd_speed_mps,mode";

/// One control step's command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Action {
    /// Time of the control step, ns.
    pub t_ns: i64,
    /// The walker's heading the controller saw, radians from +x (world frame).
    pub heading_rad: f64,
    /// Direction of the commanded velocity, radians from +x (the heading itself when the
    /// commanded speed is zero).
    pub cmd_heading_rad: f64,
    /// Commanded speed, m/s.
    pub cmd_speed_mps: f64,
    /// The controller's mode: 0 by default, 1 while its manoeuvre is under way
    /// (`gazenav_sim::Controller::mode`).
    pub mode: u8,
}

/// The action in force at time `t_ns`: the last row with `t ≤ t_ns` (None before the first).
/// `actions` must be in order of time, as [`Recording::actions`] returns them.
pub fn action_at(actions: &[Action], t_ns: i64) -> Option<&Action> {
    let n = actions.partition_point(|a| a.t_ns <= t_ns);
    n.checked_sub(1).map(|i| &actions[i])
}

impl Recording {
    /// The expert's commands (`actions.csv`), in order of time; empty when the recording has
    /// none (imports). A malformed row is an error naming the file and line.
    pub fn actions(&self) -> Result<Vec<Action>> {
        let path = self.path(files::ACTIONS);
        let Some(lines) = csv_lines(&path, ACTIONS_HEADER)? else {
            return Ok(vec![]);
        };
        let mut order = MonotonicCheck::default();
        let mut out = Vec::new();
        for l in lines {
            let (n, l) = l?;
            let p = split(&path, n, &l, 5)?;
            let t_ns = field(&path, n, "t_ns", p[0])?;
            order
                .check(t_ns)
                .map_err(|m| DataError::line(&path, n, m.to_string()))?;
            let num = |k: usize, name: &str| -> Result<f64> {
                finite(&path, n, name, field(&path, n, name, p[k])?)
            };
            out.push(Action {
                t_ns,
                heading_rad: num(1, "heading_rad")?,
                cmd_heading_rad: num(2, "cmd_heading_rad")?,
                cmd_speed_mps: num(3, "cmd_speed_mps")?,
                mode: field(&path, n, "mode", p[4])?,
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::RecordingWriter;
    use crate::{Camera, Meta, Scenario};

    fn writer(dir: &std::path::Path, id: &str) -> RecordingWriter {
        let cam = Camera::pinhole_fov(32, 24, 90.0, 70.0);
        RecordingWriter::create(dir, Meta::new(id, Scenario::Other, cam, 0)).unwrap()
    }

    fn act(t_ns: i64, mode: u8) -> Action {
        Action {
            t_ns,
            heading_rad: 0.1 + t_ns as f64 * 1e-9,
            cmd_heading_rad: -std::f64::consts::PI / 3.0,
            cmd_speed_mps: 1.0 / 3.0,
            mode,
        }
    }

    #[test]
    fn actions_round_trip_exactly_and_are_absent_without_a_file() {
        let d = tempfile::tempdir().unwrap();
        let rows = [act(0, 0), act(20_000_000, 1), act(40_000_000, 0)];
        let mut w = writer(d.path(), "a");
        for a in &rows {
            w.action(a).unwrap();
        }
        let rec = Recording::open(w.finish().unwrap()).unwrap();
        assert_eq!(rec.actions().unwrap(), rows);
        // Time must increase, as in every stream.
        let mut w = writer(d.path(), "b");
        w.action(&rows[1]).unwrap();
        assert!(w.action(&rows[0]).is_err());
        drop(w);
        let rec = Recording::open(writer(d.path(), "c").finish().unwrap()).unwrap();
        assert!(!rec.path(files::ACTIONS).exists());
        assert!(rec.actions().unwrap().is_empty());
    }

    #[test]
    fn bad_action_rows_name_the_file_and_line() {
        let d = tempfile::tempdir().unwrap();
        let rec = Recording::open(writer(d.path(), "r").finish().unwrap()).unwrap();
        let path = rec.path(files::ACTIONS);
        for (body, needle) in [
            ("0,0.1,0.2,1.0,0\n5,0.1,x,1.0,0\n", "cmd_heading_rad"),
            ("0,0.1,0.2,1.0,0\n5,0.1,0.2,1.0\n", "4 fields"),
            ("0,0.1,0.2,1.0,0\n5,0.1,0.2,NaN,0\n", "cmd_speed_mps"),
            ("0,0.1,0.2,1.0,0\n5,0.1,0.2,1.0,300\n", "mode"),
            ("5,0.1,0.2,1.0,0\n5,0.1,0.2,1.0,0\n", "line 3"),
        ] {
            std::fs::write(&path, format!("{ACTIONS_HEADER}\n{body}")).unwrap();
            let e = rec.actions().unwrap_err().to_string();
            assert!(
                e.contains("actions.csv") && e.contains("line 3") && e.contains(needle),
                "{e}"
            );
        }
        std::fs::write(&path, "t_ns,heading\n").unwrap();
        let e = rec.actions().unwrap_err().to_string();
        assert!(e.contains("actions.csv") && e.contains("line 1"), "{e}");
    }

    #[test]
    fn action_at_takes_the_last_row_at_or_before_the_time() {
        let rows = [act(0, 0), act(20, 1), act(40, 0)];
        assert_eq!(action_at(&rows, -1), None);
        assert_eq!(action_at(&rows, 0).unwrap().t_ns, 0);
        assert_eq!(action_at(&rows, 19).unwrap().t_ns, 0);
        assert_eq!(action_at(&rows, 20).unwrap().t_ns, 20);
        assert_eq!(action_at(&rows, 39).unwrap().mode, 1);
        assert_eq!(action_at(&rows, 1000).unwrap().t_ns, 40);
        assert_eq!(action_at(&[], 5), None);
    }
}
