-- The views U0 accepted for each fine task (issue 13, the mission report): a JSON array of
-- {uav, step, quality, view_local, seed}. Empty for rows from before it was kept. And the UAV whose
-- offer of its open views to neighbours stands (a_coop = 1), for the dashboard's offers in flight.

ALTER TABLE fine_tasks ADD COLUMN views_json TEXT NOT NULL DEFAULT '[]';
ALTER TABLE fine_tasks ADD COLUMN offered_by INTEGER;
