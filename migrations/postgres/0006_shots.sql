-- Every image each UAV took (SQLite's 0010_shots.sql): where it stood, where its gimbal aimed and
-- at which focal length, for flight-plan export. One row per (mission, step, uav).

CREATE TABLE shots (
    mission  BIGINT NOT NULL REFERENCES missions (seq),
    step     BIGINT NOT NULL,
    uav      BIGINT NOT NULL,
    x        DOUBLE PRECISION NOT NULL,
    y        DOUBLE PRECISION NOT NULL,
    z        DOUBLE PRECISION NOT NULL,
    aim_x    DOUBLE PRECISION NOT NULL,
    aim_y    DOUBLE PRECISION NOT NULL,
    aim_z    DOUBLE PRECISION NOT NULL,
    fine     BOOLEAN NOT NULL,
    elements BIGINT NOT NULL,
    PRIMARY KEY (mission, step, uav)
);
