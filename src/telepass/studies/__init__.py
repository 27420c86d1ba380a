"""Many runs answering one question: sweeps, complementarity maps, Section VI."""
