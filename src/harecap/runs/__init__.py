"""Running suites: the episode loop, run directories, resume and sharding."""
