//! The result spool: every finished result is on local disk before it is uploaded.
//!
//! A simulation costs minutes of CPU; its result must survive a lost reply, a coordinator
//! restart or the worker being killed between finishing and hearing the acknowledgement. One
//! file per result, `<job id>-<lease token>.json`, holding the job id, the lease token and the
//! result, written atomically (temporary file, fsync, rename, fsync of the directory) so that a
//! crash leaves either the whole file or none. The file is removed only once the coordinator has
//! acknowledged the result. A file that cannot be read back is renamed `*.corrupt` and reported:
//! skipped, never deleted, so that nothing is lost silently.

use std::fmt;
use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use serde_json::{json, Value};

const SPOOL_FORMAT: &str = "pulsefarm-spool/1";
const TEMPORARY_PREFIX: &str = ".tmp-";
/// A temporary file this old was abandoned by a crashed writer.
const ABANDONED_AFTER: Duration = Duration::from_secs(600);

/// A spool operation that failed, naming the file.
#[derive(Debug)]
pub struct SpoolError {
    pub path: PathBuf,
    pub action: &'static str,
    pub source: io::Error,
}

impl fmt::Display for SpoolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "spool: cannot {} {}: {}", self.action, self.path.display(), self.source)
    }
}

impl std::error::Error for SpoolError {}

fn io_error(path: &Path, action: &'static str) -> impl FnOnce(io::Error) -> SpoolError {
    let path = path.to_path_buf();
    move |source| SpoolError { path, action, source }
}

/// One result waiting for its acknowledgement.
#[derive(Clone, Debug, PartialEq)]
pub struct SpooledResult {
    pub job_id: u64,
    pub lease_token: String,
    pub result: Value,
    pub path: PathBuf,
}

/// A spool file that could not be read back; it has been renamed to `set_aside`.
#[derive(Clone, Debug, PartialEq)]
pub struct SpoolProblem {
    pub path: PathBuf,
    pub set_aside: PathBuf,
    pub reason: String,
}

#[derive(Clone, Debug)]
pub struct Spool {
    dir: PathBuf,
}

impl Spool {
    /// Opens (creating if needed) the spool directory and clears abandoned temporary files.
    pub fn open(dir: &Path) -> Result<Spool, SpoolError> {
        if dir.exists() && !dir.is_dir() {
            let source = io::Error::new(io::ErrorKind::NotADirectory, "it is not a directory");
            return Err(SpoolError { path: dir.to_path_buf(), action: "use", source });
        }
        fs::create_dir_all(dir).map_err(io_error(dir, "create"))?;
        let spool = Spool { dir: dir.to_path_buf() };
        for path in spool.entries_named(|name| name.starts_with(TEMPORARY_PREFIX))? {
            let age = fs::metadata(&path).and_then(|m| m.modified()).ok().and_then(|t| t.elapsed().ok());
            if age.is_some_and(|age| age > ABANDONED_AFTER) {
                let _ = fs::remove_file(&path);
            }
        }
        Ok(spool)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes a result durably and returns its entry.
    pub fn write(&self, job_id: u64, lease_token: &str, result: &Value) -> Result<SpooledResult, SpoolError> {
        let name = format!("{job_id}-{}.json", file_safe(lease_token));
        let path = self.dir.join(&name);
        let nanos = SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
        let temporary = self.dir.join(format!("{TEMPORARY_PREFIX}{}-{nanos}-{name}", std::process::id()));
        let body = json!({ "format": SPOOL_FORMAT, "job_id": job_id, "lease_token": lease_token, "result": result });
        let bytes = serde_json::to_vec(&body).expect("a JSON value serialises");
        let written = File::create(&temporary).map_err(io_error(&temporary, "create")).and_then(|mut file| {
            file.write_all(&bytes).map_err(io_error(&temporary, "write"))?;
            file.sync_all().map_err(io_error(&temporary, "fsync"))
        });
        if let Err(e) =
            written.and_then(|()| fs::rename(&temporary, &path).map_err(io_error(&path, "rename into place")))
        {
            // A full disk: give back what the partial file took, at once.
            let _ = fs::remove_file(&temporary);
            return Err(e);
        }
        // The rename is durable only once the directory entry is.
        File::open(&self.dir).and_then(|d| d.sync_all()).map_err(io_error(&self.dir, "fsync"))?;
        Ok(SpooledResult { job_id, lease_token: lease_token.to_string(), result: result.clone(), path })
    }

    /// Every result waiting for an acknowledgement, oldest job id first, and the files that
    /// could not be read (already set aside).
    pub fn pending(&self) -> Result<(Vec<SpooledResult>, Vec<SpoolProblem>), SpoolError> {
        let mut results = Vec::new();
        let mut problems = Vec::new();
        for path in self.entries_named(|name| name.ends_with(".json") && !name.starts_with(TEMPORARY_PREFIX))? {
            match read_entry(&path) {
                Ok(entry) => results.push(entry),
                Err(reason) => problems.push(self.set_aside(&path, "corrupt", reason)?),
            }
        }
        results.sort_by_key(|r| r.job_id);
        Ok((results, problems))
    }

    /// The coordinator acknowledged the result: the file may go.
    pub fn remove(&self, entry: &SpooledResult) -> Result<(), SpoolError> {
        match fs::remove_file(&entry.path) {
            // Another worker sharing the spool resent and removed it first.
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            other => other.map_err(io_error(&entry.path, "remove")),
        }
    }

    /// The coordinator refused the result for good (a 4xx): keep the file, out of the resend
    /// list, as evidence for the bug report.
    pub fn reject(&self, entry: &SpooledResult, reason: String) -> Result<SpoolProblem, SpoolError> {
        self.set_aside(&entry.path, "rejected", reason)
    }

    fn set_aside(&self, path: &Path, suffix: &str, reason: String) -> Result<SpoolProblem, SpoolError> {
        let set_aside = path.with_extension(format!("json.{suffix}"));
        fs::rename(path, &set_aside).map_err(io_error(path, "set aside"))?;
        Ok(SpoolProblem { path: path.to_path_buf(), set_aside, reason })
    }

    fn entries_named(&self, keep: impl Fn(&str) -> bool) -> Result<Vec<PathBuf>, SpoolError> {
        let mut paths = Vec::new();
        for entry in fs::read_dir(&self.dir).map_err(io_error(&self.dir, "list"))? {
            let entry = entry.map_err(io_error(&self.dir, "list"))?;
            if entry.file_name().to_str().is_some_and(&keep) {
                paths.push(entry.path());
            }
        }
        paths.sort();
        Ok(paths)
    }
}

/// Lease tokens are hex; anything else is replaced so that a token can never name a path.
fn file_safe(token: &str) -> String {
    token.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

fn read_entry(path: &Path) -> Result<SpooledResult, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("cannot read: {e}"))?;
    let value: Value = serde_json::from_str(&text).map_err(|e| format!("not JSON: {e}"))?;
    if value["format"] != SPOOL_FORMAT {
        return Err(format!("format is {}, expected {SPOOL_FORMAT:?}", value["format"]));
    }
    let job_id = value["job_id"].as_u64().ok_or("job_id: missing or not an unsigned integer")?;
    let lease_token = value["lease_token"].as_str().ok_or("lease_token: missing or not a string")?.to_string();
    let result = value.get("result").filter(|r| r.is_object()).ok_or("result: missing or not an object")?.clone();
    Ok(SpooledResult { job_id, lease_token, result, path: path.to_path_buf() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pulsefarm-spool-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_written_result_is_read_back_exactly_and_removed_on_acknowledgement() {
        let dir = scratch("roundtrip");
        let spool = Spool::open(&dir).unwrap();
        let result = json!({ "kind": "noop", "payload": "abc", "x": 0.1 + 0.2 });
        let written = spool.write(17, "00ff", &result).unwrap();
        spool.write(3, "aa11", &json!({ "kind": "noop" })).unwrap();
        let (pending, problems) = spool.pending().unwrap();
        assert!(problems.is_empty());
        assert_eq!(pending.iter().map(|p| p.job_id).collect::<Vec<_>>(), [3, 17]);
        assert_eq!(pending[1], written);
        assert_eq!(pending[1].result["x"].as_f64().unwrap().to_bits(), (0.1f64 + 0.2).to_bits());
        spool.remove(&pending[1]).unwrap();
        spool.remove(&pending[1]).unwrap();
        assert_eq!(spool.pending().unwrap().0.len(), 1);
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_reopened_spool_resumes_what_was_left() {
        let dir = scratch("resume");
        Spool::open(&dir).unwrap().write(5, "beef", &json!({ "kind": "noop" })).unwrap();
        let (pending, _) = Spool::open(&dir).unwrap().pending().unwrap();
        assert_eq!(pending.len(), 1);
        assert_eq!((pending[0].job_id, pending[0].lease_token.as_str()), (5, "beef"));
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_corrupt_file_is_reported_and_set_aside_not_deleted() {
        let dir = scratch("corrupt");
        let spool = Spool::open(&dir).unwrap();
        spool.write(1, "aa", &json!({ "kind": "noop" })).unwrap();
        fs::write(dir.join("2-bb.json"), "{\"format\": \"pulsefarm-spool/1\", \"job_id\": 2, trunc").unwrap();
        fs::write(dir.join("3-cc.json"), "{\"format\": \"other\"}").unwrap();
        let (pending, problems) = spool.pending().unwrap();
        assert_eq!(pending.len(), 1);
        assert_eq!(problems.len(), 2);
        assert!(problems[0].reason.starts_with("not JSON"), "{}", problems[0].reason);
        assert!(problems[1].reason.contains("format"), "{}", problems[1].reason);
        for problem in &problems {
            assert!(problem.set_aside.exists() && !problem.path.exists());
            assert!(problem.set_aside.to_string_lossy().ends_with(".json.corrupt"));
        }
        assert_eq!(spool.pending().unwrap().1.len(), 0, "set-aside files are not read again");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn temporary_files_are_never_taken_for_results() {
        let dir = scratch("temporary");
        let spool = Spool::open(&dir).unwrap();
        fs::write(dir.join(".tmp-1-2-9-aa.json"), "{\"half\":").unwrap();
        let (pending, problems) = spool.pending().unwrap();
        assert!(pending.is_empty() && problems.is_empty());
        assert!(dir.join(".tmp-1-2-9-aa.json").exists(), "a fresh temporary file may still be being written");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_rejected_result_is_kept_out_of_the_resend_list() {
        let dir = scratch("rejected");
        let spool = Spool::open(&dir).unwrap();
        let entry = spool.write(9, "../../etc", &json!({ "kind": "noop" })).unwrap();
        assert_eq!(entry.path.parent().unwrap(), dir, "a token never names a path outside the spool");
        let problem = spool.reject(&entry, "400 invalid_request".into()).unwrap();
        assert!(problem.set_aside.to_string_lossy().ends_with(".json.rejected"));
        assert!(spool.pending().unwrap().0.is_empty());
        let _ = fs::remove_dir_all(&dir);
    }
}
