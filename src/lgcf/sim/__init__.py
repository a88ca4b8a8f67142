"""Simulation engine: closed-loop runs of both axes and their results container."""
