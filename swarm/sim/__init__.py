"""Single-process reference simulator: continuous plant, sampled controllers."""
