-- U0 replicas and mission leases (issue 16): several U0 processes may share one store. Each
-- replica records where workers reach it and when it was last alive; each running mission is
-- flown by exactly one replica at a time, under a lease with a fencing token.

-- U0 replicas (issue 16): each running U0 process, with where workers reach it and when it was last alive.
CREATE TABLE replicas (
    id           TEXT PRIMARY KEY,
    grpc_url     TEXT NOT NULL,
    heartbeat_ms INTEGER NOT NULL   -- the database's clock, ms since the Unix epoch
);
-- Who flies each running mission: exactly one replica at a time. `token` grows by one at every
-- change of owner (the fencing token): a step commits only if the token it was started under is
-- still the row's, checked in the commit's own transaction.
CREATE TABLE mission_leases (
    mission_id TEXT PRIMARY KEY REFERENCES missions (id),
    owner      TEXT NOT NULL,
    token      INTEGER NOT NULL,
    expires_ms INTEGER NOT NULL      -- the database's clock, ms since the Unix epoch
);
CREATE INDEX mission_leases_by_owner ON mission_leases (owner);

-- The replica that handed each running job to its worker: only it can tell whether the worker
-- is still there; a job whose replica stopped heartbeating goes back to the queue.
ALTER TABLE jobs ADD COLUMN replica TEXT;
