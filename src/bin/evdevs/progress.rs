//! Progress on stderr for the long commands (`sweep`, `optimize`): an indicatif bar with a
//! message on a terminal, a line per 10 % otherwise.

use std::io::{IsTerminal, Write as _};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A progress display of `total` steps of `unit` (`points`, `evaluations`).
pub struct Bar {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    /// Last tenth reported (plain lines).
    tenth: AtomicU64,
    start: Instant,
    /// The command's name, for the plain lines.
    what: &'static str,
    unit: &'static str,
}

impl Bar {
    /// A bar for `total` steps of `unit`, labelled `what` on plain lines.
    pub fn new(what: &'static str, unit: &'static str, total: u64) -> Bar {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(total);
            let template = format!(
                "{{spinner}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{per_sec}}, ETA {{eta}} {{msg}}"
            );
            b.set_style(
                indicatif::ProgressStyle::with_template(&template)
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        Bar {
            bar,
            total,
            tenth: AtomicU64::new(0),
            start: Instant::now(),
            what,
            unit,
        }
    }

    /// `done` steps are done; `message` (the best so far, say) goes after the rate.
    pub fn update(&self, done: u64, message: Option<String>) {
        if let Some(b) = &self.bar {
            b.set_position(done);
            if let Some(m) = message {
                b.set_message(m);
            }
            return;
        }
        if self.total == 0 {
            return;
        }
        let tenth = done * 10 / self.total;
        let before = self.tenth.fetch_max(tenth, Ordering::Relaxed);
        if tenth > before {
            let secs = self.start.elapsed().as_secs_f64();
            let rate = done as f64 / secs.max(1e-9);
            let eta = (self.total - done.min(self.total)) as f64 / rate.max(1e-9);
            let _ = writeln!(
                std::io::stderr(),
                "{}: {}% ({done}/{} {}, {rate:.1} {}/s, ETA {eta:.0} s){}",
                self.what,
                tenth * 10,
                self.total,
                self.unit,
                self.unit,
                message.map(|m| format!(", {m}")).unwrap_or_default()
            );
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
