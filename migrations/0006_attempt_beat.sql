-- The beat a leased simulation is in, as its worker's last heartbeat said (NULL: no heartbeat
-- carried one), so the dashboard can show how far a running subject has got.

ALTER TABLE attempts ADD COLUMN beat INTEGER;
