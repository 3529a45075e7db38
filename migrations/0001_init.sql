-- Kestrel's store: missions and their world state, U0's fine-task queue, UAV leases,
-- detections, workers, jobs and job metrics.

CREATE TABLE missions (
    seq             INTEGER PRIMARY KEY,         -- compact key for the detections of the mission
    id              TEXT NOT NULL UNIQUE,
    name            TEXT NOT NULL,
    spec_json       TEXT NOT NULL,
    seed            INTEGER NOT NULL,
    policy          TEXT NOT NULL,
    lockstep        INTEGER NOT NULL,
    status          TEXT NOT NULL,            -- running | completed | cancelled | failed
    step            INTEGER NOT NULL DEFAULT 0,
    horizon         INTEGER NOT NULL,
    uavs            INTEGER NOT NULL,
    task_points     INTEGER NOT NULL,
    metrics_json    TEXT NOT NULL,
    detections      INTEGER NOT NULL DEFAULT 0,  -- rows in detections, kept with each step's commit
    error           TEXT,
    idempotency_key TEXT UNIQUE,
    created_at      TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

-- The environment's dynamic state after the last committed step: what a restarted U0 resumes from.
CREATE TABLE snapshots (
    mission_id TEXT PRIMARY KEY REFERENCES missions (id),
    step       INTEGER NOT NULL,
    state_json TEXT NOT NULL
);

CREATE TABLE task_points (
    mission_id TEXT NOT NULL REFERENCES missions (id),
    task       INTEGER NOT NULL,
    x          REAL NOT NULL,
    y          REAL NOT NULL,
    z          REAL NOT NULL,
    radius     REAL NOT NULL,
    bands      INTEGER NOT NULL,
    sectors    INTEGER NOT NULL,
    PRIMARY KEY (mission_id, task)
) WITHOUT ROWID;

-- Surface elements c_{d,b} with their importance weights and capture state.
CREATE TABLE elements (
    mission_id TEXT NOT NULL REFERENCES missions (id),
    task       INTEGER NOT NULL,
    element    INTEGER NOT NULL,
    class      TEXT NOT NULL,                 -- key | normal | uninspected
    weight     REAL NOT NULL,
    captured   INTEGER NOT NULL,
    c_coarse   REAL NOT NULL,
    q_final    REAL NOT NULL,
    suspected  INTEGER NOT NULL,
    PRIMARY KEY (mission_id, task, element)
) WITHOUT ROWID;

-- U0's fine-task queue and its history.
CREATE TABLE fine_tasks (
    mission_id  TEXT NOT NULL REFERENCES missions (id),
    id          INTEGER NOT NULL,
    task        INTEGER NOT NULL,
    element     INTEGER NOT NULL,
    priority    REAL NOT NULL,
    status      TEXT NOT NULL,                -- queued | active | done | expired
    deadline    INTEGER NOT NULL,
    views_done  INTEGER NOT NULL,
    cooperators TEXT NOT NULL,                -- JSON array of UAV indices (U_coop)
    PRIMARY KEY (mission_id, id)
) WITHOUT ROWID;

-- UAVs with their latest state and the worker holding their lease.
CREATE TABLE uavs (
    mission_id       TEXT NOT NULL REFERENCES missions (id),
    uav              INTEGER NOT NULL,
    x                REAL NOT NULL,
    y                REAL NOT NULL,
    z                REAL NOT NULL,
    energy           REAL NOT NULL,
    assignment       TEXT NOT NULL,
    worker_id        TEXT,
    lease_expires_at TEXT,
    PRIMARY KEY (mission_id, uav)
) WITHOUT ROWID;

-- Each screened image once: (mission, step, uav). Its detections are stored with it, in the same
-- transaction, so a batch sent twice is stored once without a unique check on every detection.
CREATE TABLE images (
    mission INTEGER NOT NULL REFERENCES missions (seq),
    step    INTEGER NOT NULL,
    uav     INTEGER NOT NULL,
    PRIMARY KEY (mission, step, uav)
) WITHOUT ROWID;

-- One row per element per screened image.
CREATE TABLE detections (
    id          INTEGER PRIMARY KEY,              -- rowid: increasing, the pagination cursor
    mission     INTEGER NOT NULL REFERENCES missions (seq),
    step        INTEGER NOT NULL,
    uav         INTEGER NOT NULL,
    task        INTEGER NOT NULL,
    element     INTEGER NOT NULL,
    quality     REAL NOT NULL,
    crack       REAL NOT NULL,
    corrosion   REAL NOT NULL,
    loosening   REAL NOT NULL,
    deformation REAL NOT NULL,
    c_coarse    REAL NOT NULL
);
CREATE INDEX detections_by_mission ON detections (mission, id);

CREATE TABLE workers (
    id                TEXT PRIMARY KEY,
    name              TEXT NOT NULL,
    capabilities_json TEXT NOT NULL,
    registered_at     TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

CREATE TABLE jobs (
    id          TEXT PRIMARY KEY,
    kind        TEXT NOT NULL,
    spec_json   TEXT NOT NULL,
    status      TEXT NOT NULL,                -- queued | running | succeeded | failed | cancelled
    worker_id   TEXT,
    result_json TEXT,
    error       TEXT,
    created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

CREATE TABLE job_metrics (
    job_id TEXT NOT NULL REFERENCES jobs (id),
    step   INTEGER NOT NULL,
    name   TEXT NOT NULL,
    value  REAL NOT NULL,
    PRIMARY KEY (job_id, step, name)
) WITHOUT ROWID;
