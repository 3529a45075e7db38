-- Mutual TLS for workers: a token may be bound to a client certificate (the hex SHA-256 of its
-- DER), and is then accepted only on a connection that presented that certificate.
ALTER TABLE tokens ADD COLUMN cert_sha256 TEXT;
