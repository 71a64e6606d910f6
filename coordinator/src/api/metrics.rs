//! `/metrics` in the Prometheus text format: counters of what the API answered, kept in
//! memory since start, and gauges read from the database at scrape time.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::Mutex;

use crate::queue::{views, QueueError, Store};

/// Counters by (metric, labels as written in the exposition: `status="404",code="not_found"`).
#[derive(Debug, Default)]
pub struct Metrics {
    counters: Mutex<BTreeMap<(&'static str, String), u64>>,
}

/// (metric, label name, help).
const COUNTERS: [(&str, &str, &str); 6] = [
    ("pulsefarm_leases_total", "status", "Lease requests answered, by status."),
    ("pulsefarm_heartbeats_total", "result", "Heartbeats answered, by result."),
    ("pulsefarm_completions_total", "outcome", "Results posted, by outcome."),
    ("pulsefarm_failures_total", "outcome", "Failures reported, by outcome."),
    ("pulsefarm_releases_total", "outcome", "Releases, by outcome."),
    (
        "pulsefarm_http_errors_total",
        "status",
        "Error responses (status 400 and above), by status and error code (`none`: a response \
         without the API's JSON body, such as 405 or a 408 of the request timeout).",
    ),
];

impl Metrics {
    pub fn count(&self, metric: &'static str, label: &str) {
        let label_name = COUNTERS.iter().find(|c| c.0 == metric).map_or("kind", |c| c.1);
        self.add(metric, format!("{label_name}=\"{}\"", escape_label(label)));
    }

    /// One error response of `status` with the API's `code` (`none` if it has none).
    pub fn count_error(&self, status: u16, code: &str) {
        self.add("pulsefarm_http_errors_total", format!("status=\"{status}\",code=\"{}\"", escape_label(code)));
    }

    fn add(&self, metric: &'static str, labels: String) {
        let mut counters = self.counters.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        *counters.entry((metric, labels)).or_default() += 1;
    }

    fn render_counters(&self, out: &mut String) {
        let counters = self.counters.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        for (metric, _, help) in COUNTERS {
            let _ = writeln!(out, "# HELP {metric} {help}\n# TYPE {metric} counter");
            for ((name, labels), value) in counters.iter() {
                if *name == metric {
                    let _ = writeln!(out, "{metric}{{{labels}}} {value}");
                }
            }
        }
    }
}

/// A label value as the text format wants it: backslash, quote and newline escaped.
fn escape_label(value: &str) -> String {
    value.replace('\\', "\\\\").replace('"', "\\\"").replace('\n', "\\n")
}

/// The outermost layer of the API: every response of status 400 or above is counted by status
/// and code, whichever layer made it (a handler, the token check, the body limit, the router's
/// fallback or method check, the request timeout).
pub async fn count_errors(
    axum::extract::State(metrics): axum::extract::State<std::sync::Arc<Metrics>>,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    let response = next.run(request).await;
    let status = response.status();
    if status.is_client_error() || status.is_server_error() {
        let code = response.extensions().get::<super::error::ErrorCode>().map_or("none", |code| code.0);
        metrics.count_error(status.as_u16(), code);
    }
    response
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
        (
            "pulsefarm_throughput_per_hour",
            "Jobs succeeded per hour over the last hour (or since the work resumed within it).",
            status.throughput_per_hour,
        ),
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
