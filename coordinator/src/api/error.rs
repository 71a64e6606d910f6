//! [`ApiError`]: every failure of the API as a status code and the doc's JSON body
//! `{"code", "message"}`. Internal errors are logged with their details and answered with a
//! generic message, never echoed.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use protocol::farm::ApiErrorBody;

use crate::queue::QueueError;

#[derive(Debug)]
pub enum ApiError {
    Unauthorized,
    NotFound(String),
    /// Malformed JSON, wrong shape, non-finite number: the message names the JSON path.
    InvalidRequest(String),
    PayloadTooLarge(String),
    LeaseLost(String),
    WorkerQuarantined(String),
    Conflict(String),
    /// The database's disk is full (507): logged, and echoed, since the worker's operator needs
    /// it as much as the coordinator's; the worker keeps its result and retries.
    InsufficientStorage(String),
    /// Logged, never echoed.
    Internal(String),
}

impl ApiError {
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::Unauthorized => StatusCode::UNAUTHORIZED,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::InvalidRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::PayloadTooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::LeaseLost(_) | ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::WorkerQuarantined(_) => StatusCode::FORBIDDEN,
            ApiError::InsufficientStorage(_) => StatusCode::INSUFFICIENT_STORAGE,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    pub fn code(&self) -> &'static str {
        match self {
            ApiError::Unauthorized => "unauthorized",
            ApiError::NotFound(_) => "not_found",
            ApiError::InvalidRequest(_) => "invalid_request",
            ApiError::PayloadTooLarge(_) => "payload_too_large",
            ApiError::LeaseLost(_) => "lease_lost",
            ApiError::WorkerQuarantined(_) => "worker_quarantined",
            ApiError::Conflict(_) => "conflict",
            ApiError::InsufficientStorage(_) => "insufficient_storage",
            ApiError::Internal(_) => "internal",
        }
    }

    fn message(&self) -> String {
        match self {
            ApiError::Unauthorized => "a missing or wrong bearer token (Authorization: Bearer <token>)".into(),
            ApiError::Internal(_) => "an internal error; the coordinator's log has the details".into(),
            ApiError::NotFound(m)
            | ApiError::InvalidRequest(m)
            | ApiError::PayloadTooLarge(m)
            | ApiError::LeaseLost(m)
            | ApiError::WorkerQuarantined(m)
            | ApiError::InsufficientStorage(m)
            | ApiError::Conflict(m) => m.clone(),
        }
    }
}

impl From<QueueError> for ApiError {
    fn from(e: QueueError) -> Self {
        match e {
            QueueError::NoSuchJob(_) => ApiError::NotFound(e.to_string()),
            QueueError::LeaseLost { .. } => ApiError::LeaseLost(e.to_string()),
            QueueError::WorkerQuarantined { .. } => ApiError::WorkerQuarantined(e.to_string()),
            QueueError::WrongKind(message) => ApiError::InvalidRequest(message),
            QueueError::Conflict(message) => ApiError::Conflict(message),
            QueueError::DiskFull { .. } => ApiError::InsufficientStorage(e.to_string()),
            QueueError::Study(_) | QueueError::Database(_) | QueueError::Corrupt(_) => {
                ApiError::Internal(e.to_string())
            }
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        match &self {
            ApiError::Internal(details) => crate::log(&format!("internal error: {details}")),
            ApiError::InsufficientStorage(details) => crate::log(details),
            _ => {}
        }
        let body = ApiErrorBody { code: self.code().into(), message: self.message() };
        let mut response = (self.status(), Json(body)).into_response();
        // For the metrics layer, which counts every error response by status and code.
        response.extensions_mut().insert(ErrorCode(self.code()));
        response
    }
}

/// The code of an error response made from an [`ApiError`] (a response extension).
#[derive(Clone, Copy, Debug)]
pub struct ErrorCode(pub &'static str);
