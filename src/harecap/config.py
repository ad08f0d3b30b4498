"""Run configuration: puts together the config sections that live next to each component."""
