-- Who asked for each mission and job (issue 14): the token, so U0 can bound what one token has
-- running or queued. NULL for rows from before tokens.

ALTER TABLE missions ADD COLUMN token_id TEXT;
ALTER TABLE jobs ADD COLUMN token_id TEXT;
CREATE INDEX missions_by_owner ON missions (token_id, status);
CREATE INDEX jobs_by_owner ON jobs (token_id, status);
