-- Bearer tokens (issue 14): who may call U0, and in which role. Only a SHA-256 of each token's
-- secret is kept; `kestrel token create` prints the token once. A worker belongs to the token
-- that registered it, so no other token can open its session.

CREATE TABLE tokens (
    id          TEXT PRIMARY KEY,                -- public part of the token, shown by `token list`
    name        TEXT NOT NULL,
    role        TEXT NOT NULL CHECK (role IN ('viewer', 'operator', 'worker')),
    secret_hash TEXT NOT NULL,                   -- hex SHA-256 of the secret part
    created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    revoked_at  TEXT
);

ALTER TABLE workers ADD COLUMN token_id TEXT REFERENCES tokens (id);
