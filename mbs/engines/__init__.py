"""Engines: independent ways to integrate the same coupled model (mbs.model.CoupledModel)."""
