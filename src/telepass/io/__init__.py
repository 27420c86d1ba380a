"""Files telepass writes: output directories, their record and lock, provenance, JSON."""
