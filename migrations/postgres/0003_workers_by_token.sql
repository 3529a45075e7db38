-- Each registration counts and trims its token's workers (the oldest past the cap go): an index
-- for that, by token and age.
CREATE INDEX workers_by_token ON workers (token_id, registered_at);
