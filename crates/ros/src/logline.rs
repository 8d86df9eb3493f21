//! Log lines about what arrives from the network: at most one per
//! `graph.log_every_s` per kind, with a count of those left out, and anything a peer wrote quoted
//! — control characters escaped (a newline cannot forge a line, an escape sequence cannot paint
//! the terminal) and cut to [`MAX_QUOTED_CHARS`].

use std::time::{Duration, Instant};

/// Characters of peer-supplied text a log line keeps.
pub const MAX_QUOTED_CHARS: usize = 160;

/// `text` made safe for one log line: control characters (newline, escape, …) as Rust escapes,
/// at most [`MAX_QUOTED_CHARS`] characters, and how much was cut.
pub fn quoted(text: &str) -> String {
    let mut out = String::new();
    for (kept, (i, c)) in text.char_indices().enumerate() {
        if kept == MAX_QUOTED_CHARS {
            out.push_str(&format!("… ({} more bytes)", text.len() - i));
            return out;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Lets one line through per period; counts the rest.
#[derive(Debug, Clone)]
pub struct Throttle {
    period: Duration,
    last: Option<Instant>,
    suppressed: u64,
}

impl Throttle {
    /// One line per `period`.
    pub fn new(period: Duration) -> Self {
        Self {
            period,
            last: None,
            suppressed: 0,
        }
    }

    /// Its period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Whether a line may be written at `now`: `Some(n)` with the number of lines left out since
    /// the last one, or `None` (counted).
    pub fn pass(&mut self, now: Instant) -> Option<u64> {
        match self.last {
            Some(t) if now.saturating_duration_since(t) < self.period => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last = Some(now);
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }

    /// [`Self::pass`] now, as the suffix of the line to write: `""` or `" (N more like it
    /// left out)"`.
    pub fn line(&mut self) -> Option<String> {
        self.pass(Instant::now()).map(|n| {
            if n == 0 {
                String::new()
            } else {
                format!(" ({n} more like it left out)")
            }
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn quoted_text_is_one_short_line() {
        assert_eq!(quoted("base_link"), "base_link");
        let forged = "x\n2026-12-16T00:00:00Z  INFO forged line\u{1b}[31m";
        let q = quoted(forged);
        assert!(!q.chars().any(char::is_control), "{q:?}");
        assert_eq!(q, "x\\n2026-12-16T00:00:00Z  INFO forged line\\u{1b}[31m");
        let long = "é".repeat(60_000);
        let q = quoted(&long);
        assert_eq!(
            q,
            format!(
                "{}… ({} more bytes)",
                "é".repeat(MAX_QUOTED_CHARS),
                2 * (60_000 - MAX_QUOTED_CHARS)
            )
        );
    }

    #[test]
    fn throttle_lets_one_line_per_period_and_counts_the_rest() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut t = Throttle::new(Duration::from_secs(1));
        assert_eq!(t.pass(ms(0)), Some(0));
        // A bad publisher at 1 kHz for 2.5 s: three lines, the others counted.
        let passed: Vec<(u64, u64)> = (1..2500)
            .filter_map(|i| t.pass(ms(i)).map(|n| (i, n)))
            .collect();
        assert_eq!(passed, vec![(1000, 999), (2000, 999)]);
        assert_eq!(t.pass(ms(5000)), Some(499));
    }
}
