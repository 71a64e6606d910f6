-- The farm's job queue: one study per database, one job per subject, an audit trail of
-- attempts, first-result-wins results, the analysed beat's waveforms and the workers.
-- Times are integer milliseconds since the Unix epoch (UTC); tokens are 32 hex digits.

CREATE TABLE study (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    name TEXT NOT NULL,
    -- 'simulate' (a study file) or 'noop' (coordinator serve --test-jobs N).
    kind TEXT NOT NULL CHECK (kind IN ('simulate', 'noop')),
    config_json TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    created_ms INTEGER NOT NULL
);

CREATE TABLE jobs (
    id INTEGER PRIMARY KEY,
    subject_index INTEGER NOT NULL UNIQUE,
    split TEXT NOT NULL CHECK (split IN ('train', 'test')),
    kind TEXT NOT NULL CHECK (kind IN ('simulate', 'noop')),
    -- The JobSpec sent to workers: the stored parameters are the truth, never a re-draw.
    spec_json TEXT NOT NULL,
    -- The subject-level sampled variables (HR, σ, a, α, β, γ, …) as a JSON object.
    variables_json TEXT NOT NULL DEFAULT '{}',
    state TEXT NOT NULL CHECK (state IN ('queued', 'leased', 'succeeded', 'failed', 'cancelled')),
    attempts INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
    max_attempts INTEGER NOT NULL CHECK (max_attempts >= 1),
    -- A queued job backing off may not be leased before this instant.
    not_before_ms INTEGER NOT NULL DEFAULT 0,
    lease_token TEXT,
    lease_expires_ms INTEGER,
    lease_worker TEXT,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    -- A permanent failure is never retried.
    failed_permanently INTEGER NOT NULL DEFAULT 0,
    last_error TEXT,
    created_ms INTEGER NOT NULL,
    updated_ms INTEGER NOT NULL,
    finished_ms INTEGER,
    CHECK ((state = 'leased') = (lease_token IS NOT NULL AND lease_expires_ms IS NOT NULL))
);

-- The claim scans queued jobs in id order; the reaper scans leases by expiry.
CREATE INDEX jobs_queued ON jobs (id) WHERE state = 'queued';
CREATE INDEX jobs_leased ON jobs (lease_expires_ms) WHERE state = 'leased';
CREATE INDEX jobs_finished ON jobs (finished_ms) WHERE finished_ms IS NOT NULL;

CREATE TABLE attempts (
    id INTEGER PRIMARY KEY,
    job_id INTEGER NOT NULL REFERENCES jobs (id),
    -- The job's attempt count when this lease was granted.
    attempt INTEGER NOT NULL,
    token TEXT NOT NULL UNIQUE,
    worker_id TEXT NOT NULL,
    outcome TEXT NOT NULL CHECK (outcome IN
        ('running', 'succeeded', 'failed', 'expired', 'released', 'duplicate', 'superseded')),
    error TEXT,
    log_tail TEXT,
    -- A duplicate result's checksum (compared with the recorded one).
    checksum TEXT,
    started_ms INTEGER NOT NULL,
    -- When the lease ended (completion, failure, release, expiry or being superseded).
    ended_ms INTEGER,
    last_heartbeat_ms INTEGER
);

CREATE INDEX attempts_job ON attempts (job_id);
CREATE INDEX attempts_worker ON attempts (worker_id);

CREATE TABLE results (
    job_id INTEGER PRIMARY KEY REFERENCES jobs (id),
    token TEXT NOT NULL REFERENCES attempts (token),
    -- SHA-256 of the result without its provenance (deterministic runs give equal checksums).
    checksum TEXT NOT NULL,
    -- The JobResult without its waveforms.
    result_json TEXT NOT NULL,
    accepted INTEGER,
    code_version TEXT NOT NULL,
    host TEXT NOT NULL,
    worker_id TEXT NOT NULL,
    wall_time_s REAL NOT NULL,
    discretization TEXT NOT NULL,
    time_step_s REAL NOT NULL,
    beats INTEGER NOT NULL,
    elements INTEGER NOT NULL,
    received_ms INTEGER NOT NULL
);

-- The failing acceptance criteria of each rejected result (for the status view's breakdown).
CREATE TABLE result_rejections (
    job_id INTEGER NOT NULL REFERENCES results (job_id),
    criterion TEXT NOT NULL,
    PRIMARY KEY (job_id, criterion)
);

-- The analysed beat: f32 little-endian, byte-shuffled, deflated (see queue/waveform_codec.rs).
CREATE TABLE waveforms (
    job_id INTEGER PRIMARY KEY REFERENCES results (job_id),
    encoding TEXT NOT NULL,
    sample_interval_s REAL NOT NULL,
    samples INTEGER NOT NULL,
    site_names_json TEXT NOT NULL,
    data BLOB NOT NULL
);

CREATE TABLE workers (
    worker_id TEXT PRIMARY KEY,
    host TEXT NOT NULL,
    version TEXT NOT NULL,
    slots INTEGER NOT NULL,
    first_seen_ms INTEGER NOT NULL,
    last_seen_ms INTEGER NOT NULL,
    succeeded INTEGER NOT NULL DEFAULT 0,
    failed INTEGER NOT NULL DEFAULT 0,
    -- Failures in a row on different jobs; reset by a success.
    consecutive_failures INTEGER NOT NULL DEFAULT 0,
    last_failed_job INTEGER,
    quarantined_ms INTEGER
);
