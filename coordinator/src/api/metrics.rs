//! `/metrics` in the Prometheus text format: counters of what the API answered, kept in
//! memory since start, and gauges read from the database at scrape time.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::Mutex;

use crate::queue::{views, QueueError, Store};

/// Counters by (metric, label value).
#[derive(Debug, Default)]
pub struct Metrics {
    counters: Mutex<BTreeMap<(&'static str, &'static str, String), u64>>,
}

/// (metric, label name, help).
const COUNTERS: [(&str, &str, &str); 6] = [
    ("pulsefarm_leases_total", "status", "Lease requests answered, by status."),
    ("pulsefarm_heartbeats_total", "result", "Heartbeats answered, by result."),
    ("pulsefarm_completions_total", "outcome", "Results posted, by outcome."),
    ("pulsefarm_failures_total", "outcome", "Failures reported, by outcome."),
    ("pulsefarm_releases_total", "outcome", "Releases, by outcome."),
    ("pulsefarm_http_errors_total", "code", "Error responses, by error code."),
];

impl Metrics {
    pub fn count(&self, metric: &'static str, label: &str) {
        let label_name = COUNTERS.iter().find(|c| c.0 == metric).map_or("kind", |c| c.1);
        let mut counters = self.counters.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        *counters.entry((metric, label_name, label.to_string())).or_default() += 1;
    }

    pub fn count_error(&self, code: &str) {
        self.count("pulsefarm_http_errors_total", code);
    }

    fn render_counters(&self, out: &mut String) {
        let counters = self.counters.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        for (metric, _, help) in COUNTERS {
            let _ = writeln!(out, "# HELP {metric} {help}\n# TYPE {metric} counter");
            for ((name, label_name, label), value) in counters.iter() {
                if *name == metric {
                    let _ = writeln!(out, "{metric}{{{label_name}=\"{label}\"}} {value}");
                }
            }
        }
    }
}

/// The whole exposition: counters, then the queue's gauges.
pub async fn render(metrics: &Metrics, store: &Store, now: crate::queue::Millis) -> Result<String, QueueError> {
    let mut out = String::new();
    metrics.render_counters(&mut out);
    let status = views::status(store, now).await?;
    let c = &status.counts;
    let _ = writeln!(out, "# HELP pulsefarm_jobs Jobs by state.\n# TYPE pulsefarm_jobs gauge");
    for (state, n) in [
        ("queued", c.queued),
        ("leased", c.leased),
        ("succeeded", c.succeeded),
        ("failed", c.failed),
        ("cancelled", c.cancelled),
    ] {
        let _ = writeln!(out, "pulsefarm_jobs{{state=\"{state}\"}} {n}");
    }
    let gauges = [
        ("pulsefarm_jobs_delayed", "Queued jobs backing off.", status.delayed as f64),
        ("pulsefarm_throughput_per_hour", "Jobs succeeded per hour over the last hour (or since the work resumed within it).", status.throughput_per_hour),
        ("pulsefarm_workers_active", "Workers holding a lease.", status.workers.active as f64),
        ("pulsefarm_workers_quarantined", "Quarantined workers.", status.workers.quarantined as f64),
        (
            "pulsefarm_results_accepted",
            "Results that passed the acceptance filters.",
            status.acceptance.accepted as f64,
        ),
    ];
    for (name, help, value) in gauges {
        let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} gauge\n{name} {value}");
    }
    Ok(out)
}
