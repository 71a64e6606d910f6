-- Whether an attempt's lease was given back (SIGTERM drain) without using an attempt. Kept
-- apart from `outcome`, which a late result from that lease may still turn into `succeeded` or
-- `duplicate`: the job's attempt count is the number of attempts with released = 0.

ALTER TABLE attempts ADD COLUMN released INTEGER NOT NULL DEFAULT 0;
UPDATE attempts SET released = 1 WHERE outcome = 'released';
