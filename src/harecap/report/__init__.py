"""Reports from trajectories only: tables, statistics and plots."""
