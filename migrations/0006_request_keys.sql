-- Idempotency keys belong to the token that sent them (the IETF Idempotency-Key draft: a key
-- identifies one client's request). Before, a key was unique across every client: a second
-- operator reusing the first one's key and body got the first one's mission back. Missions keep
-- their key in `request_key`, unique per token; jobs get one too. `missions.idempotency_key` is no
-- longer written.
ALTER TABLE missions ADD COLUMN request_key TEXT;
UPDATE missions SET request_key = idempotency_key;
CREATE UNIQUE INDEX missions_by_request_key ON missions (token_id, request_key);
ALTER TABLE jobs ADD COLUMN request_key TEXT;
CREATE UNIQUE INDEX jobs_by_request_key ON jobs (token_id, request_key);
