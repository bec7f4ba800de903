//! Per-node health counters (received, published, dropped, errors, processing latency),
//! logged every period and once at the end.

use std::time::{Duration, Instant};

#[derive(Debug)]
pub struct Health {
    node: String,
    period: Option<Duration>,
    last_log: Instant,
    pub received: u64,
    pub published: u64,
    pub dropped: u64,
    pub errors: u64,
    /// Processing latencies since the last log, and over the whole run.
    latencies_us: Vec<u64>,
    run_latencies_us: Vec<u64>,
    /// When the first and the last processed input finished (for the processing rate).
    first_done: Option<Instant>,
    last_done: Option<Instant>,
}

/// Where nodes write their end-of-run statistics (`<dir>/<node>.json`) when set.
pub const STATS_DIR_ENV: &str = "MANIGRAPH_STATS_DIR";

/// Latency percentiles of one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencySummary {
    pub count: usize,
    pub p50_us: u64,
    pub p99_us: u64,
    pub max_us: u64,
}

impl Health {
    pub fn new(node: &str, period: Option<Duration>) -> Self {
        Self {
            node: node.to_owned(),
            period,
            last_log: Instant::now(),
            received: 0,
            published: 0,
            dropped: 0,
            errors: 0,
            latencies_us: Vec::new(),
            run_latencies_us: Vec::new(),
            first_done: None,
            last_done: None,
        }
    }

    pub fn record_latency(&mut self, latency: Duration) {
        let us = u64::try_from(latency.as_micros()).unwrap_or(u64::MAX);
        self.latencies_us.push(us);
        self.run_latencies_us.push(us);
        let now = Instant::now();
        self.first_done.get_or_insert(now);
        self.last_done = Some(now);
    }

    /// Inputs processed per second between the first and the last one.
    pub fn rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.first_done?, self.last_done?);
        let seconds = last.duration_since(first).as_secs_f64();
        let intervals = self.run_latencies_us.len().saturating_sub(1);
        (seconds > 0.0 && intervals > 0).then(|| intervals as f64 / seconds)
    }

    /// Logs the final counters and, when `MANIGRAPH_STATS_DIR` is set, writes the run's
    /// statistics to `<dir>/<node>.json` (for benchmarks over a whole launch).
    pub fn finish(&mut self) {
        self.log();
        let Some(dir) = std::env::var_os(STATS_DIR_ENV) else {
            return;
        };
        let path = std::path::Path::new(&dir).join(format!("{}.json", self.node));
        if let Err(e) =
            std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, self.run_json()))
        {
            tracing::warn!("writing statistics to {}: {e}", path.display());
        }
    }

    /// Latencies since the last log.
    pub fn latency_summary(&self) -> Option<LatencySummary> {
        summarise(&self.latencies_us)
    }

    /// Latencies over the whole run.
    pub fn run_latency_summary(&self) -> Option<LatencySummary> {
        summarise(&self.run_latencies_us)
    }

    /// The run's counters and latencies as JSON (a node's `stats_file`).
    pub fn run_json(&self) -> String {
        let latency = self.run_latency_summary().map_or_else(
            || "null".to_owned(),
            |l| {
                format!(
                    "{{\"count\": {}, \"p50_us\": {}, \"p99_us\": {}, \"max_us\": {}}}",
                    l.count, l.p50_us, l.p99_us, l.max_us
                )
            },
        );
        let rate = self
            .rate_hz()
            .map_or_else(|| "null".to_owned(), |r| format!("{r:.3}"));
        format!(
            "{{\"node\": \"{}\", \"received\": {}, \"published\": {}, \"dropped\": {}, \"errors\": {}, \"rate_hz\": {rate}, \"latency\": {latency}}}\n",
            self.node, self.received, self.published, self.dropped, self.errors
        )
    }

    /// Logs the counters when the period has passed (call it from the node's loop); says
    /// whether it did.
    pub fn maybe_log(&mut self) -> bool {
        let due = self
            .period
            .is_some_and(|period| self.last_log.elapsed() >= period);
        if due {
            self.log();
        }
        due
    }

    /// Logs the counters now and starts a new latency period.
    pub fn log(&mut self) {
        let latency = self
            .latency_summary()
            .map(|l| {
                format!(
                    "latency p50 {} us p99 {} us max {} us",
                    l.p50_us, l.p99_us, l.max_us
                )
            })
            .unwrap_or_else(|| "no latency samples".into());
        tracing::info!(
            node = %self.node,
            received = self.received,
            published = self.published,
            dropped = self.dropped,
            errors = self.errors,
            "health: {latency}"
        );
        self.latencies_us.clear();
        self.last_log = Instant::now();
    }
}

fn summarise(latencies_us: &[u64]) -> Option<LatencySummary> {
    let mut sorted = latencies_us.to_vec();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_unstable();
    let at = |q: f64| sorted[((sorted.len() - 1) as f64 * q).round() as usize];
    Some(LatencySummary {
        count: sorted.len(),
        p50_us: at(0.5),
        p99_us: at(0.99),
        max_us: at(1.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_known_latencies() {
        let mut health = Health::new("test", None);
        assert_eq!(health.latency_summary(), None);
        for us in 1..=100 {
            health.record_latency(Duration::from_micros(us));
        }
        let summary = health.latency_summary().expect("samples");
        assert_eq!(summary.count, 100);
        assert_eq!(summary.p50_us, 51);
        assert_eq!(summary.p99_us, 99);
        assert_eq!(summary.max_us, 100);
        health.log();
        assert_eq!(health.latency_summary(), None);
        assert_eq!(health.run_latency_summary().map(|l| l.count), Some(100));
        assert!(health.run_json().contains("\"p50_us\": 51"));
    }
}
