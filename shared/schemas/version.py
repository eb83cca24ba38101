"""Version of the wire and file schemas; bump on any incompatible change."""

SCHEMA_VERSION = 1
