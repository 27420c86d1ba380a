"""Figures: one style, one module per figure family."""
