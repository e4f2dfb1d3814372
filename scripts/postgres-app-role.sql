-- The application's PostgreSQL role (README, "Serving in production"): it reads and writes the laboratory's
-- tables but can neither change nor remove an audit event, nor give itself that back (it owns nothing).
-- Run as the tables' owner (the role that runs migrate) after every migrate:
--   psql "$OWNER_URL" -v app_role=calibration_app -f scripts/postgres-app-role.sql
-- The role itself is made once by the database's administrator: createuser --pwprompt calibration_app
\set ON_ERROR_STOP on
GRANT USAGE ON SCHEMA public TO :"app_role";
GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA public TO :"app_role";
GRANT USAGE, SELECT, UPDATE ON ALL SEQUENCES IN SCHEMA public TO :"app_role";
REVOKE UPDATE, DELETE, TRUNCATE, REFERENCES, TRIGGER ON calibration_auditevent FROM :"app_role";
GRANT SELECT, INSERT ON calibration_auditevent TO :"app_role";
