"""Safety: fault injection and the supervisor (loss of tracking, controlled stop, vision gating)."""
