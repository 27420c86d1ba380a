"""What a run measured: contact verdicts, transparency and damper activity."""
