"""The telepass version (as in pyproject.toml; a test keeps them equal)."""

__version__ = "0.1.0"
