"""The two-arm station shared by the tasks: scenario, plant, camera, control, viewpoints."""
