"""The bilateral controller types: gain matrices, state-space forms, closed forms."""
