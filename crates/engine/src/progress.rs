//! What a training shows while it runs: a [`Progress`] sink receives epoch starts, running
//! losses and epoch logs; [`Bar`] draws them, [`Quiet`] drops them.

use crate::state::EpochLog;

/// Progress of a training.
pub trait Progress {
    /// An epoch of `batches` batches starts (`epoch` is 1-based, of `epochs` in this phase).
    fn epoch_start(&mut self, label: &str, epoch: usize, epochs: usize, batches: usize);
    /// A batch finished: running means of the total loss and of each named term.
    fn batch(&mut self, loss: f64, terms: &[(&str, f64)]);
    /// The epoch finished (after validation, before its checkpoint).
    fn epoch_end(&mut self, label: &str, log: &EpochLog);
    /// Asked after each epoch's checkpoint: stop now, as if killed (tests of `--resume`).
    fn stop(&mut self) -> bool {
        false
    }
}

/// No output.
pub struct Quiet;

impl Progress for Quiet {
    fn epoch_start(&mut self, _: &str, _: usize, _: usize, _: usize) {}
    fn batch(&mut self, _: f64, _: &[(&str, f64)]) {}
    fn epoch_end(&mut self, _: &str, _: &EpochLog) {}
}

/// An indicatif bar per epoch with the running losses, and one summary line per epoch on stderr
/// (which stays in a background run's log, where the bar is hidden).
#[derive(Default)]
pub struct Bar {
    bar: Option<indicatif::ProgressBar>,
}

/// `loss 0.1234 (task 0.1200, kl 0.0034)`.
fn losses(loss: f64, terms: &[(&str, f64)]) -> String {
    let mut s = format!("loss {loss:.4}");
    if !terms.is_empty() {
        let t: Vec<String> = terms.iter().map(|(n, v)| format!("{n} {v:.4}")).collect();
        s += &format!(" ({})", t.join(", "));
    }
    s
}

impl Progress for Bar {
    fn epoch_start(&mut self, label: &str, epoch: usize, epochs: usize, batches: usize) {
        let b = indicatif::ProgressBar::new(batches as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed}<{eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.set_prefix(format!("{label} epoch {epoch}/{epochs}"));
        self.bar = Some(b);
    }

    fn batch(&mut self, loss: f64, terms: &[(&str, f64)]) {
        if let Some(b) = &self.bar {
            b.set_message(losses(loss, terms));
            b.inc(1);
        }
    }

    fn epoch_end(&mut self, label: &str, l: &EpochLog) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        let terms: Vec<(&str, f64)> = l.terms.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let val = if l.val.is_empty() {
            String::new()
        } else {
            let v: Vec<String> = l.val.iter().map(|(k, v)| format!("{k} {v:.3}")).collect();
            format!(", val {}", v.join(", "))
        };
        eprintln!(
            "{label} epoch {}: {}{val} ({:.0} s)",
            l.epoch,
            losses(l.loss, &terms),
            l.secs
        );
    }
}
