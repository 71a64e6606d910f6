//! Request bodies: JSON read with the path of the first problem (`result.waveforms.sites[0].
//! pressure_pa[12]`), and the body limit answered as 413.

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, PathRejection};
use axum::extract::Path;
use axum::http::StatusCode;
use serde::de::DeserializeOwned;

use super::ApiError;

/// The body's bytes, or 413 past the limit.
pub fn bytes(body: Result<Bytes, BytesRejection>) -> Result<Bytes, ApiError> {
    body.map_err(|rejection| {
        if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::PayloadTooLarge(format!("the body exceeds the limit of {} bytes", protocol::farm::MAX_BODY_BYTES))
        } else {
            ApiError::InvalidRequest(format!("the body could not be read: {rejection}"))
        }
    })
}

/// Parses JSON, naming the path of what is wrong.
pub fn json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let deserializer = &mut serde_json::Deserializer::from_slice(bytes);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { "the body".to_string() } else { path };
        ApiError::InvalidRequest(format!("{path}: {}", e.inner()))
    })
}

/// The job id of the path.
pub fn job_id(path: Result<Path<i64>, PathRejection>) -> Result<i64, ApiError> {
    path.map(|Path(id)| id).map_err(|e| ApiError::InvalidRequest(format!("the job id in the path: {e}")))
}
