-- The final stage's fits as farm jobs (`coordinator analyze --farm`): a study may be of kind
-- 'fit' and its jobs of kind 'fit' (a batch of regression fits; such a job has no split of its
-- own, since a fit trains on the training rows and scores the test rows, so `split` is NULL and
-- `subject_index` is the job's ordinal in the analysis); the dataset the fits refer to is stored
-- once, in `datasets`; and a study still being planned is `open`: while it is, a lease with
-- nothing runnable answers wait, not done, so workers stay for the jobs still to come.
--
-- SQLite cannot change a CHECK constraint in place, so `study` and `jobs` are rebuilt by the
-- procedure of https://www.sqlite.org/lang_altertable.html#otheralter: create the new table,
-- copy every row with its id, drop the old one, rename, recreate the indexes. The store runs the
-- migrations on a connection with foreign keys off, as that procedure requires, and checks the
-- foreign keys afterwards (`attempts` and `results` still point at the same job ids).

CREATE TABLE study_new (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    name TEXT NOT NULL,
    -- 'simulate' (a study file), 'noop' (coordinator serve --test-jobs N) or 'fit' (the final
    -- stage of coordinator analyze --farm).
    kind TEXT NOT NULL CHECK (kind IN ('simulate', 'noop', 'fit')),
    config_json TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    created_ms INTEGER NOT NULL,
    -- 1 while more jobs may still be added (a fit study between its phases).
    open INTEGER NOT NULL DEFAULT 0 CHECK (open IN (0, 1))
);
INSERT INTO study_new (id, name, kind, config_json, config_hash, created_ms)
    SELECT id, name, kind, config_json, config_hash, created_ms FROM study;
DROP TABLE study;
ALTER TABLE study_new RENAME TO study;

CREATE TABLE jobs_new (
    id INTEGER PRIMARY KEY,
    -- The subject's index; for a fit job, its ordinal in the analysis.
    subject_index INTEGER NOT NULL UNIQUE,
    -- NULL for a fit job.
    split TEXT CHECK (split IN ('train', 'test')),
    kind TEXT NOT NULL CHECK (kind IN ('simulate', 'noop', 'fit')),
    spec_json TEXT NOT NULL,
    variables_json TEXT NOT NULL DEFAULT '{}',
    state TEXT NOT NULL CHECK (state IN ('queued', 'leased', 'succeeded', 'failed', 'cancelled')),
    attempts INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
    max_attempts INTEGER NOT NULL CHECK (max_attempts >= 1),
    not_before_ms INTEGER NOT NULL DEFAULT 0,
    lease_token TEXT,
    lease_expires_ms INTEGER,
    lease_worker TEXT,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    failed_permanently INTEGER NOT NULL DEFAULT 0,
    last_error TEXT,
    created_ms INTEGER NOT NULL,
    updated_ms INTEGER NOT NULL,
    finished_ms INTEGER,
    CHECK ((state = 'leased') = (lease_token IS NOT NULL AND lease_expires_ms IS NOT NULL)),
    CHECK ((kind = 'fit') = (split IS NULL))
);
INSERT INTO jobs_new (id, subject_index, split, kind, spec_json, variables_json, state, attempts, max_attempts,
        not_before_ms, lease_token, lease_expires_ms, lease_worker, cancel_requested, failed_permanently,
        last_error, created_ms, updated_ms, finished_ms)
    SELECT id, subject_index, split, kind, spec_json, variables_json, state, attempts, max_attempts,
        not_before_ms, lease_token, lease_expires_ms, lease_worker, cancel_requested, failed_permanently,
        last_error, created_ms, updated_ms, finished_ms FROM jobs;
DROP TABLE jobs;
ALTER TABLE jobs_new RENAME TO jobs;

CREATE INDEX jobs_leased ON jobs (lease_expires_ms) WHERE state = 'leased';
CREATE INDEX jobs_state_not_before ON jobs (state, not_before_ms);
CREATE INDEX jobs_finished_state ON jobs (finished_ms, state);
CREATE INDEX jobs_leased_worker ON jobs (lease_worker) WHERE state = 'leased';
CREATE INDEX jobs_queued_ready ON jobs (id, not_before_ms, attempts, max_attempts) WHERE state = 'queued';

-- The dataset of a fit study: the canonical CSV (analysis::Dataset::to_csv), served to workers
-- by GET /api/v1/datasets/{fingerprint}.
CREATE TABLE datasets (
    fingerprint TEXT PRIMARY KEY,
    csv TEXT NOT NULL,
    rows INTEGER NOT NULL,
    created_ms INTEGER NOT NULL
);
