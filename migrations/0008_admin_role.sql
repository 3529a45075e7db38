-- no-transaction
-- The admin role: an admin token reads and cancels every mission and job, where an operator acts
-- on its own. SQLite cannot change a CHECK constraint in place, so the tokens table is rebuilt
-- (SQLite's documented procedure), with foreign keys off while workers' references point at it.
PRAGMA foreign_keys = OFF;
BEGIN;
CREATE TABLE tokens_with_admin (
    id          TEXT PRIMARY KEY,
    name        TEXT NOT NULL,
    role        TEXT NOT NULL CHECK (role IN ('viewer', 'operator', 'worker', 'admin')),
    secret_hash TEXT NOT NULL,
    created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    revoked_at  TEXT
);
INSERT INTO tokens_with_admin (id, name, role, secret_hash, created_at, revoked_at)
    SELECT id, name, role, secret_hash, created_at, revoked_at FROM tokens;
DROP TABLE tokens;
ALTER TABLE tokens_with_admin RENAME TO tokens;
COMMIT;
PRAGMA foreign_keys = ON;
