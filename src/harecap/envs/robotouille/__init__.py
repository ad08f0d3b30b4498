"""Robotouille: a faithful text re-implementation that reads the upstream JSON data."""
