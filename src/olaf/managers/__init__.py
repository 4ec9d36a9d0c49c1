"""Managers built from config: observations, rewards, terminations, events, commands."""
