-- The admin role: an admin token reads and cancels every mission and job, where an operator acts
-- on its own.
ALTER TABLE tokens DROP CONSTRAINT tokens_role_check;
ALTER TABLE tokens ADD CONSTRAINT tokens_role_check CHECK (role IN ('viewer', 'operator', 'worker', 'admin'));
