"""Term functions the managers call by name: observations, rewards, terminations, events."""
