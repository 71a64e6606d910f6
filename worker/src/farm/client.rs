//! The coordinator's HTTP API as the worker sees it (docs/farm-api.md), with every answer
//! sorted into what the worker must do about it.
//!
//! Plain HTTP: the worker is built without TLS, for loopback and cluster-internal networks where
//! the bearer token is the authentication; put a TLS-terminating proxy in front of the
//! coordinator if the network between them is not trusted.

use std::fmt;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use protocol::farm::{
    ApiErrorBody, CompleteOutcome, FailOutcome, FailRequest, HeartbeatRequest, HeartbeatResponse, LeaseRequest,
    LeaseResponse, ReleaseOutcome, ReleaseRequest,
};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{json, Value};

/// How long the dataset download may take (JSON calls: the client's 60 s).
const DATASET_TIMEOUT: Duration = Duration::from_secs(300);

/// How a request to the coordinator went wrong, sorted by what the worker does next.
#[derive(Clone, Debug, PartialEq)]
pub enum RequestError {
    /// No answer, a timeout, or a 5xx: try again later (within the unreachable budget).
    Unreachable(String),
    /// 401: the token is wrong; the worker exits 78.
    Unauthorized(String),
    /// 403: this worker is quarantined; it exits 78.
    Quarantined(String),
    /// 409 `lease_lost`: the token is not the job's live lease; stop the job.
    LeaseLost(String),
    /// Any other 4xx: the coordinator refuses the request itself; resending cannot help.
    Rejected { status: u16, code: String, message: String },
}

impl fmt::Display for RequestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RequestError::Unreachable(why) => write!(f, "the coordinator is unreachable: {why}"),
            RequestError::Unauthorized(why) => write!(f, "the coordinator refused the token (401): {why}"),
            RequestError::Quarantined(why) => write!(f, "this worker is quarantined (403): {why}"),
            RequestError::LeaseLost(why) => write!(f, "the lease is lost (409): {why}"),
            RequestError::Rejected { status, code, message } => {
                write!(f, "the coordinator refused ({status} {code}): {message}")
            }
        }
    }
}

/// Since when the coordinator has not answered at all; any HTTP answer, even a 4xx, counts as
/// reached.
#[derive(Clone, Debug, Default)]
pub struct Reachability {
    failing_since: Arc<Mutex<Option<Instant>>>,
}

impl Reachability {
    fn record(&self, reached: bool) {
        let mut since = self.failing_since.lock().unwrap_or_else(|p| p.into_inner());
        match (reached, *since) {
            (true, _) => *since = None,
            (false, None) => *since = Some(Instant::now()),
            (false, Some(_)) => {}
        }
    }

    /// How long every request has failed; zero while the coordinator answers.
    pub fn unreachable_for(&self) -> Duration {
        self.failing_since.lock().unwrap_or_else(|p| p.into_inner()).map_or(Duration::ZERO, |t| t.elapsed())
    }
}

/// A connection to one coordinator, shared by every job task.
#[derive(Clone, Debug)]
pub struct Coordinator {
    http: reqwest::Client,
    base_url: String,
    token: String,
    pub reachability: Reachability,
}

impl Coordinator {
    pub fn new(base_url: &str, token: &str) -> Result<Coordinator, String> {
        let http = reqwest::Client::builder()
            .connect_timeout(Duration::from_secs(5))
            .timeout(Duration::from_secs(60))
            // Below the coordinator's header-read timeout (30 s by default), so an idle pooled
            // connection is dropped here before the server closes it under a new request.
            .pool_idle_timeout(Duration::from_secs(20))
            .build()
            .map_err(|e| format!("cannot set up the HTTP client: {e}"))?;
        Ok(Coordinator {
            http,
            base_url: base_url.trim_end_matches('/').to_string(),
            token: token.to_string(),
            reachability: Reachability::default(),
        })
    }

    pub async fn lease(&self, request: &LeaseRequest) -> Result<LeaseResponse, RequestError> {
        self.post("/api/v1/lease", request).await
    }

    pub async fn heartbeat(
        &self,
        job_id: i64,
        lease_token: &str,
        beat: Option<u32>,
    ) -> Result<HeartbeatResponse, RequestError> {
        let body = HeartbeatRequest { lease_token: lease_token.to_string(), beat };
        self.post(&format!("/api/v1/jobs/{job_id}/heartbeat"), &body).await
    }

    /// `result` is the spooled JSON of a `JobResult`, sent as it was written.
    pub async fn complete(
        &self,
        job_id: i64,
        lease_token: &str,
        result: &Value,
    ) -> Result<CompleteOutcome, RequestError> {
        let body = json!({ "lease_token": lease_token, "result": result });
        self.post(&format!("/api/v1/jobs/{job_id}/complete"), &body).await
    }

    pub async fn fail(&self, job_id: i64, request: &FailRequest) -> Result<FailOutcome, RequestError> {
        self.post(&format!("/api/v1/jobs/{job_id}/fail"), request).await
    }

    pub async fn release(&self, job_id: i64, lease_token: &str) -> Result<ReleaseOutcome, RequestError> {
        let body = ReleaseRequest { lease_token: lease_token.to_string() };
        self.post(&format!("/api/v1/jobs/{job_id}/release"), &body).await
    }

    /// The canonical CSV text of the dataset `fingerprint` names (`GET /api/v1/datasets/{fingerprint}`).
    /// An unknown fingerprint is a 404: [`RequestError::Rejected`] with the coordinator's message.
    pub async fn dataset(&self, fingerprint: &str) -> Result<String, RequestError> {
        let request = format!("GET /api/v1/datasets/{fingerprint}");
        let url = format!("{}/api/v1/datasets/{fingerprint}", self.base_url);
        // Megabytes at paper scale, to many workers at once: more time than a JSON call.
        let builder = self.http.get(&url).bearer_auth(&self.token).timeout(DATASET_TIMEOUT);
        let (status, bytes) = self.send(&request, builder).await?;
        String::from_utf8(bytes).map_err(|e| RequestError::Rejected {
            status,
            code: "unexpected_answer".into(),
            message: format!("{request}: the dataset is not UTF-8 text: {e}"),
        })
    }

    async fn post<B: Serialize, R: DeserializeOwned>(&self, path: &str, body: &B) -> Result<R, RequestError> {
        let request = format!("POST {path}");
        let url = format!("{}{path}", self.base_url);
        let (status, bytes) = self.send(&request, self.http.post(&url).bearer_auth(&self.token).json(body)).await?;
        serde_json::from_slice(&bytes).map_err(|e| RequestError::Rejected {
            status,
            code: "unexpected_answer".into(),
            message: format!("{request}: the answer is not what docs/farm-api.md says: {e}"),
        })
    }

    /// Sends the request and reads the whole answer: a 2xx status and its body, or the error.
    async fn send(&self, request: &str, builder: reqwest::RequestBuilder) -> Result<(u16, Vec<u8>), RequestError> {
        let response = match builder.send().await {
            Ok(response) => response,
            Err(e) => {
                self.reachability.record(false);
                return Err(RequestError::Unreachable(format!("{request}: {}", error_chain(&e))));
            }
        };
        let status = response.status();
        let bytes = response.bytes().await.map_err(|e| {
            self.reachability.record(false);
            RequestError::Unreachable(format!("{request}: reading the answer: {}", error_chain(&e)))
        })?;
        self.reachability.record(!status.is_server_error());
        if status.is_success() {
            return Ok((status.as_u16(), Vec::from(bytes)));
        }
        Err(classify_error(request, status.as_u16(), &bytes))
    }
}

/// Sorts a non-2xx answer to `request` (`POST /api/v1/lease`) by its status and `code`.
pub fn classify_error(request: &str, status: u16, body: &[u8]) -> RequestError {
    let parsed: Option<ApiErrorBody> = serde_json::from_slice(body).ok();
    let (code, message) = match parsed {
        Some(body) => (body.code, body.message),
        None => ("unknown".to_string(), String::from_utf8_lossy(&body[..body.len().min(300)]).into_owned()),
    };
    let message = format!("{request}: {message}");
    match status {
        401 => RequestError::Unauthorized(message),
        403 => RequestError::Quarantined(message),
        409 if code == "lease_lost" => RequestError::LeaseLost(message),
        // A proxy in front of the coordinator may answer 408/429 while it is overloaded.
        408 | 429 => RequestError::Unreachable(format!("{status} {code}: {message}")),
        s if s >= 500 => RequestError::Unreachable(format!("{status} {code}: {message}")),
        _ => RequestError::Rejected { status, code, message },
    }
}

/// An error with its causes ("error sending request: … connection refused").
fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        text.push_str(": ");
        text.push_str(&cause.to_string());
        source = cause.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(code: &str, message: &str) -> Vec<u8> {
        json!({ "code": code, "message": message }).to_string().into_bytes()
    }

    #[test]
    fn answers_are_sorted_by_status_and_code() {
        let path = "POST /api/v1/lease";
        assert!(matches!(classify_error(path, 401, &body("unauthorized", "no")), RequestError::Unauthorized(_)));
        assert!(matches!(classify_error(path, 403, &body("worker_quarantined", "q")), RequestError::Quarantined(_)));
        assert!(matches!(classify_error(path, 409, &body("lease_lost", "gone")), RequestError::LeaseLost(_)));
        assert!(matches!(classify_error(path, 503, b"bad gateway"), RequestError::Unreachable(_)));
        assert_eq!(
            classify_error(path, 409, &body("conflict", "other")),
            RequestError::Rejected {
                status: 409,
                code: "conflict".into(),
                message: "POST /api/v1/lease: other".into()
            }
        );
        let rejected = classify_error(path, 413, b"<html>too large</html>");
        assert_eq!(
            rejected,
            RequestError::Rejected {
                status: 413,
                code: "unknown".into(),
                message: "POST /api/v1/lease: <html>too large</html>".into()
            }
        );
    }

    #[test]
    fn reachability_counts_from_the_first_failure_and_resets_on_an_answer() {
        let reachability = Reachability::default();
        assert_eq!(reachability.unreachable_for(), Duration::ZERO);
        reachability.record(false);
        std::thread::sleep(Duration::from_millis(20));
        reachability.record(false);
        assert!(reachability.unreachable_for() >= Duration::from_millis(20));
        reachability.record(true);
        assert_eq!(reachability.unreachable_for(), Duration::ZERO);
    }
}
