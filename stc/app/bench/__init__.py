"""`stc bench`: solver latency, control-tick cost, scaling and peers, its plot and targets."""
