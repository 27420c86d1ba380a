"""Scenarios: the schema, loading and `--set` overrides, TOML text, built-in scenarios."""
