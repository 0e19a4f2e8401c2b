"""Gymnasium environments for motor-suspension design search (built in its own issue)."""
