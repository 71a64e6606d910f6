-- Each job row carries its subject file (≈ 37 KB), which SQLite stores in overflow pages that
-- lie before the state columns: a scan for counts by state would read the whole table (≈ 0.4 GB
-- for the paper's study). These indexes answer the status view, the claim's checks and the
-- throughput window without touching the rows.

CREATE INDEX jobs_state_not_before ON jobs (state, not_before_ms);
CREATE INDEX jobs_finished_state ON jobs (finished_ms, state);
CREATE INDEX jobs_leased_worker ON jobs (lease_worker) WHERE state = 'leased';
CREATE INDEX jobs_queued_ready ON jobs (id, not_before_ms, attempts, max_attempts) WHERE state = 'queued';
DROP INDEX jobs_queued;
DROP INDEX jobs_finished;
