"""Frequency-domain analysis (Section III-A): two-ports, passivity and stability criteria."""
