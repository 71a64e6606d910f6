-- The measures of the paper's Fig. 5 as columns of each simulate result, so the histograms of
-- the dashboard are one query rather than a parse of every stored result.

ALTER TABLE results ADD COLUMN hr_bpm REAL;
ALTER TABLE results ADD COLUMN sv_ml REAL;
ALTER TABLE results ADD COLUMN apwv_m_s REAL;
ALTER TABLE results ADD COLUMN dbp_mmhg REAL;
ALTER TABLE results ADD COLUMN sbp_mmhg REAL;
ALTER TABLE results ADD COLUMN mbp_mmhg REAL;
