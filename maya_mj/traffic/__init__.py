"""Traffic: driver profiles, the basic path planner (intents and paths) and PID control."""
