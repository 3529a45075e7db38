-- Every image each UAV took: where it stood, where its gimbal aimed and at which focal length;
-- the flown route's camera actions, which `kestrel mission export --format plan|wpl|kml` writes
-- as flight plans. One row per (mission, step, uav): a UAV takes at most one image a step.

CREATE TABLE shots (
    mission  INTEGER NOT NULL REFERENCES missions (seq),
    step     INTEGER NOT NULL,
    uav      INTEGER NOT NULL,
    x        REAL NOT NULL,
    y        REAL NOT NULL,
    z        REAL NOT NULL,
    aim_x    REAL NOT NULL,
    aim_y    REAL NOT NULL,
    aim_z    REAL NOT NULL,
    fine     INTEGER NOT NULL,   -- 1: f_max (fine), 0: f_min (coarse)
    elements INTEGER NOT NULL,   -- surface elements in view
    PRIMARY KEY (mission, step, uav)
) WITHOUT ROWID;
