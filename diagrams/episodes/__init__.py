"""The episode runner shared by the tasks: policy wiring, worker pools, seeds, records."""
